/* normalise.c: the normaliser (contract, methods and error bounds in normalise.h). */
#include "normalise.h"

#include <math.h>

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
    if (u->method != SPANFX_NORM_LUT && u->method != SPANFX_NORM_LUT_LERP && u->method != SPANFX_NORM_LUT_NR)
        return;
    const int k = u->k, quarter = 1 << (k - 2);
    const int ends = u->method == SPANFX_NORM_LUT_LERP;
    u->lut_entries = 3 * quarter + ends;
    for (int j = 0; j < u->lut_entries; j++) {
        /* m = (2^(k-2) + j + 1/2) / 2^k at the midpoint, or + 0 at the interval's start. */
        double m = ldexp((double)(quarter + j) + (ends ? 0.0 : 0.5), -k);
        u->lut[j] = (uint32_t)round_even(ldexp(1.0, u->fr) / sqrt(m));
    }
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

int64_t spanfx_norm_rom_bits(const spanfx_norm_unit *u)
{
    return (int64_t)u->lut_entries * (u->fr + 1);
}

/* S scaled from fs to fr fraction bits (truncating). */
static int64_t s_at(const spanfx_norm_unit *u, uint64_t S)
{
    return u->fr >= u->fs ? (int64_t)(S << (u->fr - u->fs)) : (int64_t)(S >> (u->fs - u->fr));
}

/* The 1/sqrt stage of `method` (a constant where the per-pixel loops call it, so the switch
 * folds away and the stage stays in registers). */
FX_ALWAYS_INLINE void rsqrt(const spanfx_norm_unit *u, int method, uint64_t S, uint64_t *mant, int *e)
{
    const int fr = u->fr;
    const int64_t one = INT64_C(1) << fr;
    int64_t r;
    *e = 0;
    switch (method) {
    case SPANFX_NORM_NONE:
        *mant = (uint64_t)one;
        return;
    case SPANFX_NORM_TAYLOR1:
        r = fx_floor_shr(3 * one - s_at(u, S), 1);
        *mant = r < 0 ? 0 : (uint64_t)r;
        return;
    case SPANFX_NORM_TAYLOR2: {
        int64_t x = s_at(u, S) - one;
        r = one - fx_floor_shr(x, 1) + fx_floor_shr(3 * x * x, fr + 3);
        *mant = r < 0 ? 0 : (uint64_t)r;
        return;
    }
    default: break;
    }
    /* Even normalisation: S = m 2^(2q) with m in [1/4, 1); 1/sqrt(s) = 1/sqrt(m) 2^(fs/2 - q). */
    const int k = u->k, t = fx_bitlen(S), q = (t + 1) / 2, sh = 2 * q - k;
    uint64_t top = sh >= 0 ? S >> sh : S << -sh;
    int j = (int)top - (1 << (k - 2));
    *e = u->fs / 2 - q;
    if (method == SPANFX_NORM_LUT) {
        *mant = u->lut[j];
        return;
    }
    if (method == SPANFX_NORM_LUT_LERP) {
        int64_t a = u->lut[j], b = u->lut[j + 1];
        int64_t frac = sh > 0 ? (int64_t)(S & ((UINT64_C(1) << sh) - 1u)) : 0;
        *mant = (uint64_t)(a + (sh > 0 ? fx_floor_shr((b - a) * frac, sh) : 0));
        return;
    }
    /* lut_nr: m as uQ0.g, y <- y (3 - m y^2) / 2 with truncated products. */
    const int g = fr + 2;
    const int64_t M = (int64_t)(2 * q <= g ? S << (g - 2 * q) : S >> (2 * q - g));
    int64_t y = u->lut[j];
    for (int it = 0; it < u->iterations; it++) {
        int64_t y2 = (y * y) >> fr;
        int64_t my2 = (M * y2) >> g;
        int64_t tt = 3 * one - my2;
        if (tt < 0) tt = 0;
        y = (y * tt) >> (fr + 1);
    }
    *mant = (uint64_t)y;
}

void spanfx_norm_rsqrt(const spanfx_norm_unit *u, uint64_t S, uint64_t *mant, int *e)
{
    rsqrt(u, u->method, S, mant, e);
}

/* The per-pixel loop of one method and rounding mode; each caller below passes constants. */
FX_ALWAYS_INLINE void norm_loop(const spanfx_norm_unit *u, int method, fx_round rnd, const int64_t *const in[3],
                                int64_t n, int64_t *const out[3], spanfx_counters *c)
{
    const fx_fmt nin = fx_sq(1, u->fn), nout = fx_sq(1, u->fu), sfmt = fx_uq(2, u->fs);
    uint64_t *sat = &c->sat[SPANFX_UNIT_NORMALISE];
    /* A block at a time, stage by stage: N.N of every pixel, then 1/sqrt of every pixel, then
     * the scaling; each stage's pixels are independent, so the long multiply chain of the
     * Newton step of one pixel overlaps the next pixel's instead of stalling on it. */
    enum { NB = 64 };
    int64_t v[3][NB], S[NB];
    uint64_t R[NB];
    int e[NB];
    for (int64_t p0 = 0; p0 < n; p0 += NB) {
        const int64_t m = n - p0 < NB ? n - p0 : NB;
        for (int64_t p = 0; p < m; p++) {
            uint64_t sum = 0;
            for (int i = 0; i < 3; i++) {
                v[i][p] = fx_narrow(in[i][p0 + p], 0, nin, FX_TRUNC, FX_SAT, sat);
                sum += (uint64_t)(v[i][p] * v[i][p]);
            }
            S[p] = fx_narrow((int64_t)(sum >> (2 * u->fn - u->fs)), 0, sfmt, FX_TRUNC, FX_SAT, sat);
        }
        if (method == SPANFX_NORM_EXACT) {
            for (int64_t p = 0; p < m; p++) {
                if (S[p] == 0) continue;
                const double len = sqrt((double)(v[0][p] * v[0][p] + v[1][p] * v[1][p] + v[2][p] * v[2][p]));
                for (int i = 0; i < 3; i++) {
                    int64_t q = round_even(ldexp((double)v[i][p] / len, u->fu));
                    out[i][p0 + p] = fx_narrow(q, 0, nout, FX_TRUNC, FX_SAT, sat);
                }
            }
        } else {
            /* N.N below one LSB (opposite normals) has no inverse root: the stage sees 1 and the
             * result is replaced by zero below */
            for (int64_t p = 0; p < m; p++) rsqrt(u, method, S[p] ? (uint64_t)S[p] : 1u, &R[p], &e[p]);
            for (int64_t p = 0; p < m; p++) {
                if (S[p] == 0) continue;
                const int shift = u->fn + u->fr - u->fu - e[p];
                for (int i = 0; i < 3; i++)
                    out[i][p0 + p] = fx_narrow(v[i][p] * (int64_t)R[p], shift, nout, rnd, FX_SAT, sat);
            }
        }
        for (int64_t p = 0; p < m; p++)
            if (S[p] == 0) {
                SPANFX_COUNT(c->norm_degenerate, 1);
                for (int i = 0; i < 3; i++) out[i][p0 + p] = 0;
            }
    }
}

FX_ALWAYS_INLINE void norm_method(const spanfx_norm_unit *u, int method, const int64_t *const in[3], int64_t n,
                                  int64_t *const out[3], spanfx_counters *c)
{
    switch (u->rnd) {
    case FX_TRUNC: norm_loop(u, method, FX_TRUNC, in, n, out, c); break;
    case FX_HALF_UP: norm_loop(u, method, FX_HALF_UP, in, n, out, c); break;
    default: norm_loop(u, method, FX_HALF_EVEN, in, n, out, c); break;
    }
}

void spanfx_norm_run(const spanfx_norm_unit *u, const int64_t *const in[3], int64_t n, int64_t *const out[3],
                     spanfx_counters *c)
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
