/* The normaliser's table methods (lut, lut_lerp, lut_nr) eight pixels at a time with AVX2, for a
 * block whose normals lie inside sQ1.fn and whose N.N fits uQ2.fs (normalise.c, norm_loop: the
 * interpolated unit normals of a mesh). Picked when the unit is set up (spanfx_norm_init sets
 * u->kernel); SPANFX_NORM256=0 in the environment keeps the block loops.
 *
 * The contract is normalise.h's, the block loops' own: S = (x^2 + y^2 + z^2) >> (2 fn - fs),
 * q = ceil(bitlen(S') / 2) for S' = max(S, 1), the table entry of the top k bits of S' / 4^q
 * (lut_lerp: a + floor((b - a) frac / 2^sh) towards the next entry b by the sh = 2q - k bits of
 * S' below them), Newton steps y <- y (3 - M y^2) / 2 with truncated products, then each N_i R
 * >> (base + q) with the rounding mode, clamped to sQ1.fu, and zero where S = 0. Why the lanes stay 32 bits
 * wide and each product 32 x 32 -> 64: normalise.c's note on the block stages.
 *
 * The last step, N_i R rounded at base + q bits, is most of the work. Where |N_i R| < 2^52
 * (fn + fr <= 48: every usual design) it is done in doubles: N_i, R and 2^-(base + q) are
 * exact, so is their product, and a rounding instruction with its mode in the instruction
 * gives the contract's rounding of it (norm256_round_pd). The widest formats keep 64-bit
 * integer lanes: AVX2 has no 64-bit arithmetic shift, so that scaling shifts N_i R + 2^62
 * logically and takes 2^(62 - sh) off (|N_i R| < 2^59, sh <= 54: the same floor). Range checks
 * are or-ed or kept as extremes across the block and read once after the pass that makes them.
 * bitlen(S') comes from the exponent of S' as a float, exact for S' < 2^24 (fs <= 22). The same
 * codes as the block loops (tests/c/test_blocks.c holds spanfx_norm_run to a pixel-at-a-time
 * reading of the contract with the kernel and without, in both scalings). */
#ifndef SPANFX_NORM256_H
#define SPANFX_NORM256_H

#include <stdint.h>

#include "kernels.h"
#include "normalise.h"

#if SPANFX_KERNELS
#define SPANFX_NORM256 1

#define NORM256_TARGET __attribute__((target("avx2,popcnt")))

/* The kernel's two ways of scaling N_i R: with doubles, exact while |N_i R| < 2^52 (fn + fr <=
 * 48: N_i below 2^(fn+1), R below 2^(fr+3)), or with 64-bit integer lanes for the widest
 * formats */
enum { NORM256_DOUBLE = 1, NORM256_WIDE = 2 };

/* Which of them the unit's formats take (0: neither, the formats are not those the kernel is
 * exact for, above), on a processor with AVX2; `up` is norm_loop's exact pre-scaling of R,
 * which the 64-bit scaling keeps within 30 bits */
static inline int spanfx_norm256_usable(const spanfx_norm_unit *u, int up)
{
    if (u->method != SPANFX_NORM_LUT && u->method != SPANFX_NORM_LUT_LERP && u->method != SPANFX_NORM_LUT_NR) return 0;
    if (u->fs > 22 || u->fn > 28 || 2 * u->fn < u->fs) return 0;
    if (!spanfx_kernel_allowed("SPANFX_NORM256") || !spanfx_cpu_avx2()) return 0;
    if (u->fn + u->fr <= 48) return NORM256_DOUBLE;
    return u->fr + 3 + up <= 30 ? NORM256_WIDE : 0;
}

/* The unsigned lanes' products a b, each shifted right by s, for results below 2^32 */
NORM256_TARGET __attribute__((always_inline)) static inline __m256i norm256_mul_shr(__m256i a, __m256i b, __m128i s)
{
    const __m256i e = _mm256_srl_epi64(_mm256_mul_epu32(a, b), s);
    const __m256i o = _mm256_srl_epi64(_mm256_mul_epu32(_mm256_srli_epi64(a, 32), _mm256_srli_epi64(b, 32)), s);
    return _mm256_blend_epi32(e, _mm256_slli_epi64(o, 32), 0xAA);
}

/* floor((p + bias) / 2^sh) for the 64-bit lanes p (|p| < 2^59), sh in [1, 62], with rounding
 * bias 2^(sh-1) - 1 + bit sh of p (half even), 2^(sh-1) (half up) or 0 (trunc): `add` is 2^62
 * plus the bias's constant part and `off` is 2^62 >> sh, both per lane */
NORM256_TARGET __attribute__((always_inline)) static inline __m256i norm256_round(__m256i p, __m256i sh, fx_round rnd,
                                                                                 __m256i add, __m256i off)
{
    __m256i w = _mm256_add_epi64(p, add);
    if (rnd == FX_HALF_EVEN) w = _mm256_add_epi64(w, _mm256_and_si256(_mm256_srlv_epi64(p, sh), _mm256_set1_epi64x(1)));
    return _mm256_sub_epi64(_mm256_srlv_epi64(w, sh), off);
}

/* The same rounding of the exact doubles x = p 2^-sh (|p| < 2^52, sh <= 53, so that x + 1/2 is
 * exact too): to nearest with ties to even, floor(x + 1/2), floor(x). The rounding mode is the
 * instruction's, not the processor's. */
NORM256_TARGET __attribute__((always_inline)) static inline __m256d norm256_round_pd(__m256d x, fx_round rnd)
{
    if (rnd == FX_HALF_EVEN) return _mm256_round_pd(x, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    if (rnd == FX_HALF_UP) return _mm256_floor_pd(_mm256_add_pd(x, _mm256_set1_pd(0.5)));
    return _mm256_floor_pd(x);
}

/* The 64-bit lanes v, |v| < 2^51, as doubles: v added to the bits of 1.5 2^52 is that double
 * plus v, exactly */
NORM256_TARGET __attribute__((always_inline)) static inline __m256d norm256_to_pd(__m256i v)
{
    return _mm256_sub_pd(_mm256_castsi256_pd(_mm256_add_epi64(v, _mm256_set1_epi64x(0x4338000000000000))),
                         _mm256_set1_pd(6755399441055744.0));
}

/* The low 32 bits of the 64-bit lanes of a (pixels 0-3) and b (pixels 4-7) as eight lanes */
NORM256_TARGET __attribute__((always_inline)) static inline __m256i norm256_pack(__m256i a, __m256i b)
{
    const __m256i idx = _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6);
    return _mm256_blend_epi32(_mm256_permutevar8x32_epi32(a, idx), _mm256_permutevar8x32_epi32(b, idx), 0xF0);
}

/* floor(d f / 2^s) of the 32-bit lanes, d signed, 0 <= f < 2^31, s in [0, 31], for results
 * within 32 bits: the products 64 bits wide, shifted logically. For a negative product that is
 * floor(p / 2^s) + 2^(64 - s), whose low 32 bits are the floor's while s <= 32. */
NORM256_TARGET __attribute__((always_inline)) static inline __m256i norm256_mul_floor(__m256i d, __m256i f, __m256i s)
{
    const __m256i se = _mm256_and_si256(s, _mm256_set1_epi64x(0xffffffff)), so = _mm256_srli_epi64(s, 32);
    const __m256i pe = _mm256_mul_epi32(d, f), po = _mm256_mul_epi32(_mm256_srli_epi64(d, 32), _mm256_srli_epi64(f, 32));
    return _mm256_blend_epi32(_mm256_srlv_epi64(pe, se), _mm256_slli_epi64(_mm256_srlv_epi64(po, so), 32), 0xAA);
}

/* What a group needs of its unit, set up once per block */
typedef struct norm256_consts {
    __m256i inbias;    /* -ilo: a register in sQ1.fn plus it lies in [0, ihi - ilo] */
    __m256i shi;       /* N.N's largest code, 32-bit lanes */
    __m256i olo;       /* the output format's least code, 64-bit lanes */
    __m256i tab[8];    /* the table in runs of eight, when it has at most 64 entries */
    int nrun, use_tab, up, base;
} norm256_consts;

/* What the groups of a block note for its end, where the block is kept or left to the loops:
 * the registers plus -ilo or-ed (a bit above ihi - ilo: one outside sQ1.fn), the lanes whose
 * N.N exceeds its largest code, and the outputs before the clamp: t - olo or-ed (64-bit
 * scaling) or their least and greatest (double scaling) */
typedef struct norm256_seen {
    __m256i in, sq, out;
    __m256d lo, hi;
} norm256_seen;

/* The table's entries at indices j: from registers when it has at most 64 entries (the entry
 * of j within each run of eight, kept where j is in that run: a gather's latency is the longest
 * step otherwise), else gathered with j clamped into the table */
NORM256_TARGET __attribute__((always_inline)) static inline __m256i norm256_entry(const spanfx_norm_unit *u,
                                                                                 const norm256_consts *kc, __m256i j)
{
    if (kc->use_tab) {
        const __m256i run = _mm256_srli_epi32(j, 3);
        __m256i R = _mm256_permutevar8x32_epi32(kc->tab[0], j);
        for (int c = 1; c < kc->nrun; c++)
            R = _mm256_blendv_epi8(R, _mm256_permutevar8x32_epi32(kc->tab[c], j),
                                   _mm256_cmpeq_epi32(run, _mm256_set1_epi32(c)));
        return R;
    }
    const __m256i jc = _mm256_min_epi32(_mm256_max_epi32(j, _mm256_setzero_si256()), _mm256_set1_epi32(u->lut_entries - 1));
    return _mm256_i32gather_epi32((const int *)u->lut, jc, 4);
}

/* The three stages of eight pixels, each run over the whole block before the next: a group's
 * steps form one long chain of dependent operations, longer than the processor's window, so
 * that run group by group the chains of successive groups would barely overlap. No branch on
 * the data. Each notes in *seen what decides whether the block is the kernel's; where it is not
 * the lanes' codes are meaningless, but every table index stays inside the table. */

/* N.N: the registers x[i][0..8) -> S[0..8), 32-bit */
NORM256_TARGET __attribute__((always_inline)) static inline void norm256_square(const spanfx_norm_unit *u,
                                                                               const norm256_consts *kc,
                                                                               const int64_t *const x[3], int32_t *S,
                                                                               norm256_seen *seen)
{
    const __m256i zero = _mm256_setzero_si256();
    __m256i sa = zero, sb = zero, in = seen->in;
    for (int i = 0; i < 3; i++) {
        const __m256i va = _mm256_loadu_si256((const __m256i *)x[i]), vb = _mm256_loadu_si256((const __m256i *)(x[i] + 4));
        in = _mm256_or_si256(in, _mm256_or_si256(_mm256_add_epi64(va, kc->inbias), _mm256_add_epi64(vb, kc->inbias)));
        /* inside sQ1.fn (at most 30 bits) a register is its low 32 bits, signed */
        sa = _mm256_add_epi64(sa, _mm256_mul_epi32(va, va));
        sb = _mm256_add_epi64(sb, _mm256_mul_epi32(vb, vb));
    }
    seen->in = in;
    const __m128i sq = _mm_cvtsi32_si128(2 * u->fn - u->fs);
    /* with the registers inside sQ1.fn, S is below 3 2^(fs+2): its low 32 bits are S */
    const __m256i v = norm256_pack(_mm256_srl_epi64(sa, sq), _mm256_srl_epi64(sb, sq));
    seen->sq = _mm256_or_si256(seen->sq, _mm256_cmpgt_epi32(v, kc->shi));
    _mm256_store_si256((__m256i *)S, v);
}

/* The inverse root: S[0..8) -> R[0..8), zero where S = 0, and Q = q; returns the mask of the
 * lanes with S = 0 */
NORM256_TARGET __attribute__((always_inline)) static inline unsigned norm256_rsqrt(const spanfx_norm_unit *u,
                                                                                  const norm256_consts *kc,
                                                                                  const int32_t *S, int32_t *R_out,
                                                                                  int32_t *Q)
{
    const int fr = u->fr, g = fr + 2, k = u->k;
    const __m256i zero = _mm256_setzero_si256(), v = _mm256_load_si256((const __m256i *)S);
    const __m256i degenerate = _mm256_cmpeq_epi32(v, zero);
    const __m256i Sr = _mm256_max_epi32(v, _mm256_set1_epi32(1));
    /* bitlen(S') - 1 is the float's unbiased exponent; q = ceil(bitlen / 2), q2 = 2q */
    const __m256i bl = _mm256_sub_epi32(_mm256_srli_epi32(_mm256_castps_si256(_mm256_cvtepi32_ps(Sr)), 23),
                                        _mm256_set1_epi32(126));
    const __m256i q2 = _mm256_andnot_si256(_mm256_set1_epi32(1), _mm256_add_epi32(bl, _mm256_set1_epi32(1)));
    /* floor(S' 2^(k - 2q)) and floor(S' 2^(g - 2q)), below 2^k and 2^g: a left shift or a right one */
    const __m256i vk = _mm256_set1_epi32(k), vg = _mm256_set1_epi32(g);
    const __m256i below = _mm256_max_epi32(_mm256_sub_epi32(q2, vk), zero); /* S' bits under the index */
    const __m256i top = _mm256_srlv_epi32(_mm256_sllv_epi32(Sr, _mm256_max_epi32(_mm256_sub_epi32(vk, q2), zero)), below);
    const __m256i j = _mm256_sub_epi32(top, _mm256_set1_epi32(1 << (k - 2)));
    __m256i R = norm256_entry(u, kc, j);
    if (u->method == SPANFX_NORM_LUT_LERP) {
        const __m256i frac = _mm256_and_si256(Sr, _mm256_sub_epi32(_mm256_sllv_epi32(_mm256_set1_epi32(1), below),
                                                                   _mm256_set1_epi32(1)));
        const __m256i b = norm256_entry(u, kc, _mm256_add_epi32(j, _mm256_set1_epi32(1)));
        R = _mm256_add_epi32(R, norm256_mul_floor(_mm256_sub_epi32(b, R), frac, below));
    }
    if (u->method == SPANFX_NORM_LUT_NR && u->iterations > 0) {
        const __m256i M = _mm256_srlv_epi32(_mm256_sllv_epi32(Sr, _mm256_max_epi32(_mm256_sub_epi32(vg, q2), zero)),
                                            _mm256_max_epi32(_mm256_sub_epi32(q2, vg), zero));
        const __m128i sfr = _mm_cvtsi32_si128(fr), sg = _mm_cvtsi32_si128(g), sfr1 = _mm_cvtsi32_si128(fr + 1);
        const __m256i three = _mm256_set1_epi32(3 << fr);
        for (int it = 0; it < u->iterations; it++) {
            const __m256i y2 = norm256_mul_shr(R, R, sfr), my2 = norm256_mul_shr(M, y2, sg);
            R = norm256_mul_shr(R, _mm256_max_epi32(_mm256_sub_epi32(three, my2), zero), sfr1);
        }
    }
    _mm256_store_si256((__m256i *)R_out, _mm256_andnot_si256(degenerate, R));
    _mm256_store_si256((__m256i *)Q, _mm256_srli_epi32(q2, 1));
    return (unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(degenerate));
}

/* The scaling: each N_i R rounded at base + q bits, the registers x[i][0..8) -> o[i][0..8) */
NORM256_TARGET __attribute__((always_inline)) static inline void
norm256_scale(fx_round rnd, int scaling, const norm256_consts *kc, const int64_t *const x[3],
              const int32_t *R_in, const int32_t *Q, int32_t *const o[3], norm256_seen *seen)
{
    const __m256i R = _mm256_load_si256((const __m256i *)R_in), q = _mm256_load_si256((const __m256i *)Q);
    if (scaling == NORM256_DOUBLE) {
        /* N_i R 2^-(base + q): R times the power of two (exponent 1023 - base - q, built in the
         * bits), then each N_i; every step exact. No 2^up here: the shift may be zero or a left one. */
        const __m256i e = _mm256_sub_epi32(_mm256_set1_epi32(1023 - kc->base), q);
        const __m256d Ra = _mm256_mul_pd(_mm256_cvtepi32_pd(_mm256_castsi256_si128(R)),
                                         _mm256_castsi256_pd(_mm256_slli_epi64(_mm256_cvtepu32_epi64(_mm256_castsi256_si128(e)), 52)));
        const __m256d Rb = _mm256_mul_pd(_mm256_cvtepi32_pd(_mm256_extracti128_si256(R, 1)),
                                         _mm256_castsi256_pd(_mm256_slli_epi64(_mm256_cvtepu32_epi64(_mm256_extracti128_si256(e, 1)), 52)));
        __m256d lo = seen->lo, hi = seen->hi;
        for (int i = 0; i < 3; i++) {
            const __m256i va = _mm256_loadu_si256((const __m256i *)x[i]), vb = _mm256_loadu_si256((const __m256i *)(x[i] + 4));
            const __m256d ta = norm256_round_pd(_mm256_mul_pd(norm256_to_pd(va), Ra), rnd);
            const __m256d tb = norm256_round_pd(_mm256_mul_pd(norm256_to_pd(vb), Rb), rnd);
            lo = _mm256_min_pd(lo, _mm256_min_pd(ta, tb));
            hi = _mm256_max_pd(hi, _mm256_max_pd(ta, tb));
            _mm256_storeu_si256((__m256i *)o[i], _mm256_set_m128i(_mm256_cvtpd_epi32(tb), _mm256_cvtpd_epi32(ta)));
        }
        seen->lo = lo;
        seen->hi = hi;
        return;
    }
    /* sh = base + q + up per pixel; R 2^up, sh and the rounding's constants as 64-bit lanes of
     * pixels 0-3 and 4-7 */
    const __m256i Ru = _mm256_slli_epi32(R, kc->up);
    const __m256i sh = _mm256_add_epi32(q, _mm256_set1_epi32(kc->base + kc->up));
    const __m256i sh_a = _mm256_cvtepu32_epi64(_mm256_castsi256_si128(sh)),
                  sh_b = _mm256_cvtepu32_epi64(_mm256_extracti128_si256(sh, 1));
    const __m256i R_a = _mm256_cvtepu32_epi64(_mm256_castsi256_si128(Ru)),
                  R_b = _mm256_cvtepu32_epi64(_mm256_extracti128_si256(Ru, 1));
    const __m256i one = _mm256_set1_epi64x(1), big = _mm256_set1_epi64x(INT64_C(1) << 62);
    __m256i add_a = big, add_b = big;
    if (rnd != FX_TRUNC) {
        const __m256i d = rnd == FX_HALF_EVEN ? one : _mm256_setzero_si256();
        add_a = _mm256_sub_epi64(_mm256_add_epi64(big, _mm256_sllv_epi64(one, _mm256_sub_epi64(sh_a, one))), d);
        add_b = _mm256_sub_epi64(_mm256_add_epi64(big, _mm256_sllv_epi64(one, _mm256_sub_epi64(sh_b, one))), d);
    }
    const __m256i off_a = _mm256_srlv_epi64(big, sh_a), off_b = _mm256_srlv_epi64(big, sh_b);
    __m256i out = seen->out;
    for (int i = 0; i < 3; i++) {
        const __m256i va = _mm256_loadu_si256((const __m256i *)x[i]), vb = _mm256_loadu_si256((const __m256i *)(x[i] + 4));
        const __m256i ta = norm256_round(_mm256_mul_epi32(va, R_a), sh_a, rnd, add_a, off_a);
        const __m256i tb = norm256_round(_mm256_mul_epi32(vb, R_b), sh_b, rnd, add_b, off_b);
        out = _mm256_or_si256(out, _mm256_or_si256(_mm256_sub_epi64(ta, kc->olo), _mm256_sub_epi64(tb, kc->olo)));
        _mm256_storeu_si256((__m256i *)o[i], norm256_pack(ta, tb));
    }
    seen->out = out;
}

/* Pixels [p0, p0 + m) of the block loops' registers `in` into out, m <= 256, with the input
 * format [ilo, ihi], N.N's largest code shi and the output format [olo, ohi] (sQ1.fn, uQ2.fs,
 * sQ1.fu: ihi - ilo and ohi - olo are one less than a power of two); the degenerate pixels are
 * added to *degenerate. Returns 1, having counted nothing, when a pixel needs a clamp or a count
 * the kernel does not make (a register outside sQ1.fn, N.N or an output saturating): the block
 * loops then draw and count the block, with the same codes. */
NORM256_TARGET __attribute__((unused)) static int norm256_block(const spanfx_norm_unit *u, fx_round rnd, const int64_t *const in[3], int64_t p0,
                                        int m, int32_t *const out[3], int up, int base, int64_t ilo, int64_t ihi,
                                        int64_t shi, int64_t olo, int64_t ohi, uint64_t *degenerate)
{
    norm256_consts kc;
    kc.inbias = _mm256_set1_epi64x(-ilo);
    kc.shi = _mm256_set1_epi32((int32_t)shi);
    kc.olo = _mm256_set1_epi64x(olo);
    kc.up = up;
    kc.base = base;
    kc.nrun = (u->lut_entries + 7) / 8;
    kc.use_tab = kc.nrun <= 8;
    /* the entries are below 2^31; past them the unit's table is zero (spanfx_norm_init) */
    if (kc.use_tab)
        for (int c = 0; c < kc.nrun; c++) kc.tab[c] = _mm256_loadu_si256((const __m256i *)(u->lut + 8 * c));
    norm256_seen seen;
    seen.in = seen.sq = seen.out = _mm256_setzero_si256();
    seen.lo = _mm256_set1_pd((double)olo);
    seen.hi = _mm256_set1_pd((double)ohi);
    /* the last pixels, padded with copies of the first of them, as a group of their own */
    const int full = m / 8 * 8, rest = m - full;
    int64_t xt[3][8];
    int32_t ot[3][8];
    const int64_t *const xr[3] = {xt[0], xt[1], xt[2]};
    int32_t *const orest[3] = {ot[0], ot[1], ot[2]};
    if (rest)
        for (int i = 0; i < 3; i++)
            for (int l = 0; l < 8; l++) xt[i][l] = in[i][p0 + full + (l < rest ? l : 0)];
    _Alignas(32) int32_t S[256], R[256], Q[256];
    for (int p = 0; p < full; p += 8) {
        const int64_t *const x[3] = {in[0] + p0 + p, in[1] + p0 + p, in[2] + p0 + p};
        norm256_square(u, &kc, x, S + p, &seen);
    }
    if (rest) norm256_square(u, &kc, xr, S + full, &seen);
    /* a register outside sQ1.fn or N.N outside uQ2.fs: the loops draw the block, from here */
    const __m256i inside_in = _mm256_set1_epi64x(~(ihi - ilo));
    if (!_mm256_testz_si256(seen.in, inside_in) || !_mm256_testz_si256(seen.sq, seen.sq)) return 1;
    uint64_t degen = 0;
    for (int p = 0; p < full; p += 8) degen += (uint64_t)__builtin_popcount(norm256_rsqrt(u, &kc, S + p, R + p, Q + p));
    if (rest) degen += (uint64_t)__builtin_popcount(norm256_rsqrt(u, &kc, S + full, R + full, Q + full) & ((1u << rest) - 1u));
#define NORM256_SCALE(SCALING)                                                                                    \
    for (int p = 0; p < full; p += 8) {                                                                           \
        const int64_t *const x[3] = {in[0] + p0 + p, in[1] + p0 + p, in[2] + p0 + p};                             \
        int32_t *const o[3] = {out[0] + p0 + p, out[1] + p0 + p, out[2] + p0 + p};                                \
        norm256_scale(rnd, SCALING, &kc, x, R + p, Q + p, o, &seen);                                           \
    }                                                                                                             \
    if (rest) norm256_scale(rnd, SCALING, &kc, xr, R + full, Q + full, orest, &seen);
    if (u->kernel == NORM256_DOUBLE) {
        NORM256_SCALE(NORM256_DOUBLE)
    } else {
        NORM256_SCALE(NORM256_WIDE)
    }
#undef NORM256_SCALE
    for (int i = 0; i < 3; i++)
        for (int l = 0; l < rest; l++) out[i][p0 + full + l] = ot[i][l];
    const __m256i inside_out = _mm256_set1_epi64x(~(ohi - olo));
    if (u->kernel == NORM256_DOUBLE) {
        const __m256d out_lo = _mm256_cmp_pd(seen.lo, _mm256_set1_pd((double)olo), _CMP_LT_OQ),
                      out_hi = _mm256_cmp_pd(seen.hi, _mm256_set1_pd((double)ohi), _CMP_GT_OQ);
        if (_mm256_movemask_pd(_mm256_or_pd(out_lo, out_hi))) return 1;
    } else if (!_mm256_testz_si256(seen.out, inside_out)) {
        return 1;
    }
    *degenerate += degen;
    return 0;
}
#else
#define SPANFX_NORM256 0
#endif

#endif
