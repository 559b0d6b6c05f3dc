/* fixed.h: fixed-point primitives of the span engine model.
 *
 * Contract
 *   Every stored value has a Q format: sQi.f (two's complement, 1 sign bit, i integer bits,
 *   f fraction bits, width 1+i+f) or uQi.f (width i+f). Values are held as the integer code
 *   v = real * 2^f in an int64_t container; the container is wider than any register of the
 *   model (widths are at most 62 bits, checked when a design point is validated).
 *
 *   Arithmetic that may wrap is done on uint64_t and masked back to the register width, so
 *   signed overflow never happens in C. Right shifts of negative values go through
 *   fx_floor_shr and fx_shr (>> on a signed operand only inside fx_floor_shr, where the
 *   compiler defines it). Every narrowing goes through fx_narrow (or, in the normaliser, its
 *   two halves fx_round_bias and fx_shr_biased), which takes a rounding mode and an overflow
 *   mode and counts the event. A block loop may narrow without counting and count its block
 *   afterwards from bounds of the block (fx_narrow_events): the values that fit a format form
 *   an interval, so a block whose bounds fit has no event, and only another block is counted
 *   value by value; the counts are those of one per value (tests/c/test_fixed.c,
 *   tests/c/test_blocks.c).
 *
 * Rounding modes (applied to the two's complement value, i.e. on the real number line):
 *   FX_TRUNC      floor (drop bits), the cheapest: no adder.
 *   FX_HALF_UP    floor(v + 1/2): add half an LSB, then drop bits; ties go toward +infinity.
 *   FX_HALF_EVEN  nearest, ties to the even code: no bias on symmetric data.
 *   The sign-magnitude variants used by the divider paths (fx_shr_mag) apply the same modes
 *   to the magnitude, so there FX_TRUNC is toward zero and FX_HALF_UP is half away from zero.
 *
 * Overflow modes: FX_WRAP keeps the low bits (two's complement wrap), FX_SAT clamps to the
 * format's range. Both count one event when the value did not fit.
 *
 * Tests: tests/c/test_fixed.c (every rounding mode on exact dyadic cases including negative
 * ties, saturation and wrap counting, shifts of negative values, 128-bit products).
 */
#ifndef SPANFX_FIXED_H
#define SPANFX_FIXED_H

#include <stddef.h>
#include <stdint.h>

#include "counters.h"

/* Per-pixel helpers a loop specialises on a constant argument: inlined whatever the compiler's
 * size heuristics, so that the constant folds their branches away and they are compiled for
 * the vector level of the loop that calls them (SPANFX_VECTORISED). */
#if defined(__GNUC__) || defined(__clang__)
#define FX_ALWAYS_INLINE static inline __attribute__((always_inline))
#else
#define FX_ALWAYS_INLINE static inline
#endif

typedef enum fx_round { FX_TRUNC = 0, FX_HALF_UP = 1, FX_HALF_EVEN = 2 } fx_round;
typedef enum fx_ovf { FX_WRAP = 0, FX_SAT = 1 } fx_ovf;

/* A Q format. width = is_signed + int_bits + frac_bits, at most 62. */
typedef struct fx_fmt {
    int is_signed;
    int int_bits;
    int frac_bits;
} fx_fmt;

static inline fx_fmt fx_sq(int int_bits, int frac_bits) { fx_fmt f = {1, int_bits, frac_bits}; return f; }
static inline fx_fmt fx_uq(int int_bits, int frac_bits) { fx_fmt f = {0, int_bits, frac_bits}; return f; }
static inline int fx_width(fx_fmt f) { return f.is_signed + f.int_bits + f.frac_bits; }

static inline int64_t fx_max(fx_fmt f)
{
    return (int64_t)((UINT64_C(1) << (f.int_bits + f.frac_bits)) - 1u);
}

static inline int64_t fx_min(fx_fmt f)
{
    return f.is_signed ? -fx_max(f) - 1 : 0;
}

/* Reinterprets a uint64 as int64 without implementation-defined conversion. */
static inline int64_t fx_u2s(uint64_t u)
{
    return u <= (uint64_t)INT64_MAX ? (int64_t)u : -(int64_t)(~u) - 1;
}

/* Two's complement wrap of v to a register of `width` bits (1..62), signed or not: the value
 * in [-h, 2^width - h) congruent to v, h = 2^(width-1) signed and 0 unsigned. (v + h) mod
 * 2^width, less h, in unsigned sums: no branch on the sign, whose direction follows the data
 * (a normal's components change sign across a mesh). */
static inline int64_t fx_wrap_bits(uint64_t v, int width, int is_signed)
{
    const uint64_t mask = (UINT64_C(1) << width) - 1u, h = is_signed ? UINT64_C(1) << (width - 1) : 0u;
    return fx_u2s(((v + h) & mask) - h);
}

static inline int64_t fx_wrap(int64_t v, fx_fmt f)
{
    return fx_wrap_bits((uint64_t)v, fx_width(f), f.is_signed);
}

/* Modular add and multiply in a register: the incremental DDA adder. Exact mod 2^width. */
static inline int64_t fx_add_wrap(int64_t a, int64_t b, fx_fmt f)
{
    return fx_wrap_bits((uint64_t)a + (uint64_t)b, fx_width(f), f.is_signed);
}

static inline int64_t fx_mul_wrap(int64_t a, int64_t k, fx_fmt f)
{
    return fx_wrap_bits((uint64_t)a * (uint64_t)k, fx_width(f), f.is_signed);
}

/* floor(v / 2^n) for any v and 0 <= n <= 63: the arithmetic shift, defined for negatives.
 * C leaves >> of a negative value to the implementation; GCC and Clang define it as the
 * arithmetic shift (sign extension), so with them it is one instruction, per lane in vector
 * code too. Elsewhere, without a branch on the sign (signs of normal components alternate
 * unpredictably): a negative v is complemented, shifted and complemented back. */
static inline int64_t fx_floor_shr(int64_t v, int n)
{
#if defined(__GNUC__) || defined(__clang__)
    return v >> n;
#else
    const uint64_t u = (uint64_t)v, m = UINT64_C(0) - (u >> 63);
    return fx_u2s(((u ^ m) >> n) ^ m);
#endif
}

/* Right shift by n (0..62) with a rounding mode. Precondition |v| < 2^62, so the half-LSB
 * addition cannot overflow. Inline: it sits in the per-pixel paths. Each mode is one floor
 * shift of a biased value: half_up adds half an LSB; half_even adds half an LSB less one plus
 * bit n of v (the parity of floor(v / 2^n)), which sends a tie up exactly when the floor is odd.
 * fx_round_bias gives a mode's constant part for n >= 1 and fx_shr_biased applies it, so that
 * a loop whose pixels share n computes the bias once per pixel for several values. */
static inline uint64_t fx_round_bias(int n, fx_round mode)
{
    /* 2^(n-1) built from a 32-bit power of two: gcc vectorises a loop whose lanes shift by
     * their own n only so, not a 64-bit constant shifted by a lane's count */
    const uint64_t half = (uint64_t)(UINT32_C(1) << ((n - 1) & 31)) << ((n - 1) & 32);
    return mode == FX_TRUNC ? 0 : mode == FX_HALF_UP ? half : half - 1u;
}

static inline int64_t fx_shr_biased(int64_t v, int n, uint64_t bias, fx_round mode)
{
    const uint64_t u = (uint64_t)v;
    return fx_floor_shr(fx_u2s(u + bias + (mode == FX_HALF_EVEN ? (u >> n) & 1u : 0u)), n);
}

static inline int64_t fx_shr(int64_t v, int n, fx_round mode)
{
    if (n <= 0) return v;
    return fx_shr_biased(v, n, fx_round_bias(n, mode), mode);
}

/* floor(a / b) and ceil(a / b) for b > 0, on the real number line (C's / truncates). */
static inline int64_t fx_div_floor(int64_t a, int64_t b)
{
    int64_t q = a / b;
    if ((a % b) != 0 && a < 0) q -= 1;
    return q;
}

static inline int64_t fx_div_ceil(int64_t a, int64_t b)
{
    int64_t q = a / b;
    if ((a % b) != 0 && a > 0) q += 1;
    return q;
}

/* The one narrowing helper: shifts v right by `shift` fraction bits (left when negative) with
 * rounding `rnd`, then fits the result into `out` with overflow mode `ovf`. Increments *events
 * (if non-null) when the value did not fit. Precondition |v| < 2^62. Inline: it sits in the
 * per-pixel paths. */
static inline int64_t fx_narrow(int64_t v, int shift, fx_fmt out, fx_round rnd, fx_ovf ovf, uint64_t *events)
{
    const int64_t lo = fx_min(out), hi = fx_max(out);
    /* Every case as selects, without an early return, so that a loop calling it with the
     * same shift and modes vectorises. A left shift is exact; it overflows the format iff v is
     * outside [lo, hi] / 2^k, and then saturates toward v's sign. */
    const int k = shift < 0 ? -shift : 0;
    const int64_t r = shift >= 0 ? fx_shr(v, shift, rnd) : fx_u2s((uint64_t)v << k);
    const int over = shift >= 0 ? (r > hi) | (r < lo) : (v > fx_floor_shr(hi, k)) | (v < -fx_floor_shr(-lo, k));
    if (events) SPANFX_COUNT(*events, (uint64_t)over);
    const int top = shift >= 0 ? r > hi : v > 0;
    const int64_t fitted = ovf == FX_SAT ? (top ? hi : lo) : fx_wrap(r, out);
    return over ? fitted : r;
}

/* The events fx_narrow counts over v[0..m), for bounds lo <= v[k] <= hi the caller knows.
 * The values that fit a format form an interval, and every rounding mode is monotone, so when
 * both bounds fit no value has an event; only otherwise are the values counted one by one. */
FX_ALWAYS_INLINE uint64_t fx_narrow_events(const int64_t *v, int64_t m, int64_t lo, int64_t hi, int shift, fx_fmt out,
                                           fx_round rnd, fx_ovf ovf)
{
    uint64_t ends = 0, n = 0;
    if (m <= 0) return 0;
    (void)fx_narrow(lo, shift, out, rnd, ovf, &ends);
    (void)fx_narrow(hi, shift, out, rnd, ovf, &ends);
    if (ends == 0) return 0;
    for (int64_t k = 0; k < m; k++) (void)fx_narrow(v[k], shift, out, rnd, ovf, &n);
    return n;
}

/* 64x64 -> 128-bit unsigned product, for the sign-magnitude divider paths of setup. */
typedef struct fx_u128 {
    uint64_t hi, lo;
} fx_u128;

/* The full product of two 64-bit words, and the rounding below, in 64-bit words: the reading
 * of both that any C compiler builds (fixed.c). fx_mul_u64 and fx_shr_mag are the same
 * functions on the compiler's 128-bit integers where it has them (setup runs them several times
 * a primitive); tests/c/test_fixed.c holds the two to each other. */
fx_u128 fx_mul_u64_words(uint64_t a, uint64_t b);

/* Rounds the magnitude m / 2^n (0 <= n <= 127) with mode `rnd` (on the magnitude) and returns
 * it; sets *too_big when the result does not fit in 62 bits (the result is then 2^62 - 1). */
uint64_t fx_shr_mag_words(fx_u128 m, int n, fx_round rnd, int *too_big);

#if defined(__SIZEOF_INT128__)
static inline fx_u128 fx_mul_u64(uint64_t a, uint64_t b)
{
    const unsigned __int128 p = (unsigned __int128)a * b;
    fx_u128 r;
    r.hi = (uint64_t)(p >> 64);
    r.lo = (uint64_t)p;
    return r;
}

static inline uint64_t fx_shr_mag(fx_u128 m, int n, fx_round rnd, int *too_big)
{
    const uint64_t limit = (UINT64_C(1) << 62) - 1u;
    const unsigned __int128 v = ((unsigned __int128)m.hi << 64) | m.lo;
    unsigned __int128 q = v >> n;
    if (n > 0 && rnd != FX_TRUNC) {
        const unsigned __int128 below = v & (((unsigned __int128)1 << (n - 1)) - 1u);
        const int half = (int)((v >> (n - 1)) & 1u);
        if (half && (rnd == FX_HALF_UP || below != 0 || (q & 1u))) q += 1u;
    }
    *too_big = q > limit;
    return q > limit ? limit : (uint64_t)q;
}
#else
static inline fx_u128 fx_mul_u64(uint64_t a, uint64_t b)
{
    return fx_mul_u64_words(a, b);
}

static inline uint64_t fx_shr_mag(fx_u128 m, int n, fx_round rnd, int *too_big)
{
    return fx_shr_mag_words(m, n, rnd, too_big);
}
#endif

/* Number of significant bits of x (0 for 0): the leading-zero counter of the normaliser and the
 * reciprocal seed. */
static inline int fx_bitlen(uint64_t x)
{
#if defined(__GNUC__) || defined(__clang__)
    return x ? 64 - __builtin_clzll(x) : 0;
#else
    int n = 0;
    while (x) { n++; x >>= 1; }
    return n;
#endif
}

/* The per-pixel stage loops (span DDA, normaliser, shader, quantiser, the engine's one-pass
 * Gouraud spans, the reference's rows)
 * are written so that a compiler vectorises them; SPANFX_VECTORISED builds each such entry point
 * once per x86-64 level (baseline, v3 = AVX2, v4 = AVX-512) and picks one when the library is
 * loaded. Integer code (and, in the reference, IEEE operations without contraction), so every
 * version computes the same values (tests/test_bitexact.py compares builds for each level;
 * tests/c/test_blocks.c the block loops with a pixel-at-a-time reading of each contract).
 * -DSPANFX_PORTABLE builds the one version the flags give. So do flags that already choose an
 * instruction set (-march=native, -mavx2: __AVX__ defined): helpers compiled for such flags
 * cannot be inlined into a clone of another level, and the clones would call them out of line
 * (2.6 times slower on Phong). So does ThreadSanitizer: the loader runs a clone's resolver before
 * the sanitizer's runtime is up, and the instrumented resolver crashes. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__) && !defined(SPANFX_PORTABLE) && \
    !defined(__AVX__) && !defined(__SANITIZE_THREAD__)
#define SPANFX_VECTORISED __attribute__((target_clones("default", "arch=x86-64-v3", "arch=x86-64-v4")))
#else
#define SPANFX_VECTORISED
#endif

#endif
