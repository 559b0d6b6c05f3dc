/* normalise.c: the normaliser (contract, methods and error bounds in normalise.h). */
#include "normalise.h"

#include <math.h>
#include <string.h>

#include "norm256.h"

/* The exact method and the ROM generator use only IEEE sqrt, divide and power-of-two scaling,
 * each correctly rounded, and no multiply-add a compiler could contract: the same codes come
 * out under any compiler and flags. */

/* round(v) to nearest, ties to even, for |v| < 2^52, without depending on the FP rounding
 * mode. */
static int64_t round_even(double v)
{
    double fl = floor(v);
    double fr = v - fl;
    int64_t q = (int64_t)fl;
    if (fr > 0.5 || (fr == 0.5 && (q & 1))) q += 1;
    return q;
}

/* N_i R 2^(e - fr) at fu fraction bits is N_i R shifted right by base + q; where that can be
 * below one (narrow N, wide N'), the factor is first scaled up by 2^up, exactly, so that every
 * lane shifts right by at least one (no left shift, no unshifted lane). q is at least 1 for the
 * table methods (even normalisation), fs / 2 for the series. */
static int scaling_base(const spanfx_norm_unit *u)
{
    return u->fn + u->fr - u->fu - u->fs / 2;
}

static int scaling_up(const spanfx_norm_unit *u, int method)
{
    const int qmin = method >= SPANFX_NORM_LUT ? 1 : u->fs / 2;
    return scaling_base(u) + qmin >= 1 ? 0 : 1 - (scaling_base(u) + qmin);
}

void spanfx_norm_init(spanfx_norm_unit *u, const spanfx_design *d)
{
    u->method = d->norm_method;
    u->fn = d->normal_dda_frac_bits;
    u->fs = d->norm_sq_frac_bits;
    u->fr = d->norm_frac_bits;
    u->fu = d->unit_frac_bits;
    u->k = d->norm_lut_bits;
    u->iterations = d->norm_nr_iterations;
    u->rnd = (fx_round)d->norm_round;
    u->lut_entries = 0;
    u->kernel = 0;
    if (u->method != SPANFX_NORM_LUT && u->method != SPANFX_NORM_LUT_LERP && u->method != SPANFX_NORM_LUT_NR)
        return;
    const int k = u->k, quarter = 1 << (k - 2);
    const int ends = u->method == SPANFX_NORM_LUT_LERP;
    u->lut_entries = 3 * quarter + ends;
    /* zero past the entries: norm256_block loads the table in runs of eight */
    memset(u->lut, 0, sizeof u->lut);
    for (int j = 0; j < u->lut_entries; j++) {
        /* m = (2^(k-2) + j + 1/2) / 2^k at the midpoint, or + 0 at the interval's start. */
        double m = ldexp((double)(quarter + j) + (ends ? 0.0 : 0.5), -k);
        u->lut[j] = (uint32_t)round_even(ldexp(1.0, u->fr) / sqrt(m));
    }
#if SPANFX_NORM256
    u->kernel = spanfx_norm256_usable(u, scaling_up(u, u->method));
#endif
}

int spanfx_norm_cycles(const spanfx_norm_unit *u, int pipelined)
{
    if (u->method == SPANFX_NORM_NONE) return 0;
    if (pipelined) return 1;
    switch (u->method) {
    case SPANFX_NORM_EXACT: return 6 + u->fu + 2;
    case SPANFX_NORM_TAYLOR2:
    case SPANFX_NORM_LUT_LERP: return 7;
    case SPANFX_NORM_LUT_NR: return 6 + 3 * u->iterations;
    default: return 6;
    }
}

int spanfx_norm_latency(const spanfx_norm_unit *u)
{
    if (u->method == SPANFX_NORM_EXACT) return 2;
    return u->method == SPANFX_NORM_LUT_NR ? 3 + u->iterations : 3;
}

int64_t spanfx_norm_rom_bits(const spanfx_norm_unit *u)
{
    return (int64_t)u->lut_entries * (u->fr + 1);
}

/* The stages below run a block of pixels at a time, each stage a loop over the block whose
 * shifts and table indices are per lane and whose counts are sums, so that a compiler turns it
 * into vector code (SPANFX_VECTORISED). The values a stage keeps fit in 32 bits: N_i in
 * sQ1.fn (at most 30 bits), S in uQ2.fs (26), M below 2^(fr+2) (2^26), the mantissa and the
 * Newton iterate below 2^(fr+3) (2^27: a seed below 2^(fr+1), each step at most 3/2 of the
 * last), N'_i in sQ1.fu (18); their products stay below 2^58, so the vector multiplies are
 * 32 x 32 -> 64. */
enum { NB = 256 };

/* 1/sqrt of a block of squared lengths S (uQ2.fs codes, S > 0): mantissas R in uQ1.fr and
 * q with r = R 2^-fr 2^(fs/2 - q); the series methods have q = fs/2. */
FX_ALWAYS_INLINE void rsqrt_block(const spanfx_norm_unit *u, int method, const int32_t *S, int m, int32_t *R,
                                  int32_t *q)
{
    const int fr = u->fr, fs = u->fs, k = u->k;
    const int64_t one = INT64_C(1) << fr;
    /* S at fr fraction bits (truncating) */
#define S_AT(s) (fr >= fs ? (int64_t)(s) << (fr - fs) : (int64_t)(s) >> (fs - fr))
    switch (method) {
    case SPANFX_NORM_NONE:
        for (int p = 0; p < m; p++) R[p] = (int32_t)one, q[p] = fs / 2;
        return;
    case SPANFX_NORM_TAYLOR1:
        for (int p = 0; p < m; p++) {
            const int64_t r = fx_floor_shr(3 * one - S_AT(S[p]), 1);
            R[p] = (int32_t)(r < 0 ? 0 : r);
            q[p] = fs / 2;
        }
        return;
    case SPANFX_NORM_TAYLOR2:
        for (int p = 0; p < m; p++) {
            const int64_t x = S_AT(S[p]) - one;
            const int64_t r = one - fx_floor_shr(x, 1) + fx_floor_shr(3 * x * x, fr + 3);
            R[p] = (int32_t)(r < 0 ? 0 : r);
            q[p] = fs / 2;
        }
        return;
    default: break;
    }
#undef S_AT
    /* Even normalisation: S = m 4^q with m in [1/4, 1), q = ceil(bitlen(S) / 2); the table is
     * indexed by the top k bits of m, top = S 2^k / 4^q, in [2^(k-2), 2^k). */
    int32_t j[NB];
    for (int p = 0; p < m; p++) q[p] = (fx_bitlen((uint32_t)S[p]) + 1) / 2;
    for (int p = 0; p < m; p++) j[p] = (int32_t)(((uint64_t)S[p] << k) >> (2 * q[p])) - (1 << (k - 2));
    if (method == SPANFX_NORM_LUT) {
        for (int p = 0; p < m; p++) R[p] = (int32_t)u->lut[j[p]];
        return;
    }
    if (method == SPANFX_NORM_LUT_LERP) {
        /* the bits of m below the index, sh of them (none when 2q <= k) */
        for (int p = 0; p < m; p++) {
            const int sh = 2 * q[p] - k > 0 ? 2 * q[p] - k : 0;
            const int64_t a = u->lut[j[p]], b = u->lut[j[p] + 1];
            const int64_t frac = (int64_t)((uint32_t)S[p] & ((UINT32_C(1) << sh) - 1u));
            R[p] = (int32_t)(a + fx_floor_shr((b - a) * frac, sh));
        }
        return;
    }
    /* lut_nr: m as uQ0.g, y <- y (3 - m y^2) / 2 with truncated products */
    const int g = fr + 2;
    int32_t M[NB];
    for (int p = 0; p < m; p++) {
        M[p] = (int32_t)(((uint64_t)S[p] << g) >> (2 * q[p]));
        R[p] = (int32_t)u->lut[j[p]];
    }
    for (int it = 0; it < u->iterations; it++)
        for (int p = 0; p < m; p++) {
            const int64_t y = R[p], y2 = (y * y) >> fr, my2 = ((int64_t)M[p] * y2) >> g;
            const int64_t tt = 3 * one - my2;
            R[p] = (int32_t)((y * (tt < 0 ? 0 : tt)) >> (fr + 1));
        }
}

void spanfx_norm_rsqrt(const spanfx_norm_unit *u, uint64_t S, uint64_t *mant, int *e)
{
    const int32_t s = (int32_t)S;
    int32_t R, q;
    switch (u->method) {
    case SPANFX_NORM_NONE: rsqrt_block(u, SPANFX_NORM_NONE, &s, 1, &R, &q); break;
    case SPANFX_NORM_TAYLOR1: rsqrt_block(u, SPANFX_NORM_TAYLOR1, &s, 1, &R, &q); break;
    case SPANFX_NORM_TAYLOR2: rsqrt_block(u, SPANFX_NORM_TAYLOR2, &s, 1, &R, &q); break;
    case SPANFX_NORM_LUT: rsqrt_block(u, SPANFX_NORM_LUT, &s, 1, &R, &q); break;
    case SPANFX_NORM_LUT_LERP: rsqrt_block(u, SPANFX_NORM_LUT_LERP, &s, 1, &R, &q); break;
    default: rsqrt_block(u, SPANFX_NORM_LUT_NR, &s, 1, &R, &q); break;
    }
    *mant = (uint64_t)R;
    *e = u->fs / 2 - q;
}

/* N_i R / 2^sh at fu fraction bits with the pixel's rounding bias, before the output clamp */
FX_ALWAYS_INLINE int64_t scaled(int32_t v, int32_t R, int32_t sh, uint64_t bias, fx_round rnd)
{
    return fx_shr_biased((int64_t)v * R, sh, bias, rnd);
}

/* The per-pixel loop of one method and rounding mode; each caller below passes constants. */
FX_ALWAYS_INLINE void norm_loop(const spanfx_norm_unit *u, int method, fx_round rnd, const int64_t *const in[3],
                                int64_t n, int32_t *const out[3], spanfx_counters *c)
{
    const fx_fmt nin = fx_sq(1, u->fn), nout = fx_sq(1, u->fu), sfmt = fx_uq(2, u->fs);
    const int64_t ohi = fx_max(nout), olo = fx_min(nout), ilo = fx_min(nin), ihi = fx_max(nin), shi = fx_max(sfmt);
    const int sq_shift = 2 * u->fn - u->fs;
    const int base = scaling_base(u), up = scaling_up(u, method);
    uint64_t sat = 0, degenerate = 0;
    int32_t v[3][NB], S[NB], Sr[NB], R[NB], q[NB];
    for (int64_t p0 = 0; p0 < n; p0 += NB) {
        const int m = (int)(n - p0 < NB ? n - p0 : NB);
#if SPANFX_NORM256
        /* the kernel's codes are the loops' below; a block it cannot count is left to them */
        if (u->kernel && !norm256_block(u, rnd, in, p0, m, out, up, base, ilo, ihi, shi, olo, ohi, &degenerate)) continue;
#endif
        /* The input registers saturate to sQ1.fn and N.N truncates to uQ2.fs and saturates.
         * A block is first bounded (a minimum and maximum per component): one that stays
         * inside both formats, as interpolated unit vectors do, needs neither clamp nor count;
         * the others take the clamping loops. The codes are the same either way. */
        int inside = 1;
        int64_t nn_bound = 0;
        for (int i = 0; i < 3; i++) {
            int64_t lo = INT64_MAX, hi = INT64_MIN;
            for (int p = 0; p < m; p++) {
                lo = in[i][p0 + p] < lo ? in[i][p0 + p] : lo;
                hi = in[i][p0 + p] > hi ? in[i][p0 + p] : hi;
            }
            inside &= lo >= ilo && hi <= ihi;
            const int64_t a = inside ? (-lo > hi ? -lo : hi) : 0; /* below 2^29 when inside */
            nn_bound += a * a;
        }
        if (inside) {
            for (int i = 0; i < 3; i++)
                for (int p = 0; p < m; p++) v[i][p] = (int32_t)in[i][p0 + p];
        } else {
            for (int i = 0; i < 3; i++)
                for (int p = 0; p < m; p++)
                    v[i][p] = (int32_t)fx_narrow(in[i][p0 + p], 0, nin, FX_TRUNC, FX_SAT, &sat);
        }
        if (inside && (nn_bound >> sq_shift) <= shi) {
            for (int p = 0; p < m; p++) {
                const int64_t x = v[0][p], y = v[1][p], z = v[2][p];
                S[p] = (int32_t)((uint64_t)(x * x + y * y + z * z) >> sq_shift);
            }
        } else {
            for (int p = 0; p < m; p++) {
                const int64_t x = v[0][p], y = v[1][p], z = v[2][p];
                S[p] = (int32_t)fx_narrow((int64_t)((uint64_t)(x * x + y * y + z * z) >> sq_shift), 0, sfmt,
                                          FX_TRUNC, FX_SAT, &sat);
            }
        }
        /* N.N below one LSB (opposite normals) has no inverse root: the stage sees 1 and the
         * result is replaced by zero below; such pixels are counted where the block has one */
        int32_t smin = INT32_MAX;
        for (int p = 0; p < m; p++) {
            Sr[p] = S[p] ? S[p] : 1;
            smin = S[p] < smin ? S[p] : smin;
        }
        if (smin == 0)
            for (int p = 0; p < m; p++) SPANFX_COUNT(degenerate, (uint64_t)(S[p] == 0));
        if (method == SPANFX_NORM_EXACT) {
            for (int p = 0; p < m; p++) {
                if (S[p] == 0) {
                    for (int i = 0; i < 3; i++) out[i][p0 + p] = 0;
                    continue;
                }
                const int64_t x = v[0][p], y = v[1][p], z = v[2][p];
                const double len = sqrt((double)(x * x + y * y + z * z));
                for (int i = 0; i < 3; i++)
                    out[i][p0 + p] = (int32_t)fx_narrow(round_even(ldexp((double)v[i][p] / len, u->fu)), 0, nout,
                                                        FX_TRUNC, FX_SAT, &sat);
            }
            continue;
        }
        rsqrt_block(u, method, Sr, m, R, q);
        /* per pixel, for its three components: the factor scaled by 2^up (then fr + up <= 20,
         * so it stays below 2^23 and the product below 2^52), zero for a degenerate pixel (a
         * zero vector, nothing to saturate); the shift and the rounding bias */
        int32_t sh[NB];
        uint64_t bias[NB];
        for (int p = 0; p < m; p++) {
            R[p] = S[p] == 0 ? 0 : (int32_t)((uint32_t)R[p] << up);
            sh[p] = base + q[p] + up;
            bias[p] = fx_round_bias(sh[p], rnd);
        }
        /* fx_narrow's shift and clamp, with the pixel's bias computed once for its three
         * components. Saturation is rare (sQ1.fu holds up to 2, so it takes a factor of about
         * twice 1/|N|, as `none` and the series give far from unit length): the loop only
         * notes whether a block had any, and such a block is counted again exactly. */
        uint64_t clamped = 0;
        for (int i = 0; i < 3; i++) {
            int32_t *o = out[i] + p0;
            for (int p = 0; p < m; p++) {
                const int64_t t = scaled(v[i][p], R[p], sh[p], bias[p], rnd);
                const int64_t r = t > ohi ? ohi : t < olo ? olo : t;
                clamped |= (uint64_t)(r ^ t);
                o[p] = (int32_t)r;
            }
        }
        if (clamped)
            for (int i = 0; i < 3; i++)
                for (int p = 0; p < m; p++) {
                    const int64_t t = scaled(v[i][p], R[p], sh[p], bias[p], rnd);
                    SPANFX_COUNT(sat, (uint64_t)(t > ohi || t < olo));
                }
    }
    SPANFX_COUNT(c->sat[SPANFX_UNIT_NORMALISE], sat);
    SPANFX_COUNT(c->norm_degenerate, degenerate);
}

FX_ALWAYS_INLINE void norm_method(const spanfx_norm_unit *u, int method, const int64_t *const in[3], int64_t n,
                                  int32_t *const out[3], spanfx_counters *c)
{
    switch (u->rnd) {
    case FX_TRUNC: norm_loop(u, method, FX_TRUNC, in, n, out, c); break;
    case FX_HALF_UP: norm_loop(u, method, FX_HALF_UP, in, n, out, c); break;
    default: norm_loop(u, method, FX_HALF_EVEN, in, n, out, c); break;
    }
}

SPANFX_VECTORISED void spanfx_norm_run(const spanfx_norm_unit *u, const int64_t *const in[3], int64_t n,
                                       int32_t *const out[3], spanfx_counters *c)
{
    switch (u->method) {
    case SPANFX_NORM_EXACT: norm_method(u, SPANFX_NORM_EXACT, in, n, out, c); break;
    case SPANFX_NORM_NONE: norm_method(u, SPANFX_NORM_NONE, in, n, out, c); break;
    case SPANFX_NORM_TAYLOR1: norm_method(u, SPANFX_NORM_TAYLOR1, in, n, out, c); break;
    case SPANFX_NORM_TAYLOR2: norm_method(u, SPANFX_NORM_TAYLOR2, in, n, out, c); break;
    case SPANFX_NORM_LUT: norm_method(u, SPANFX_NORM_LUT, in, n, out, c); break;
    case SPANFX_NORM_LUT_LERP: norm_method(u, SPANFX_NORM_LUT_LERP, in, n, out, c); break;
    default: norm_method(u, SPANFX_NORM_LUT_NR, in, n, out, c); break;
    }
}
