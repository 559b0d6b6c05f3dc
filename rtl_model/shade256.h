/* The shader eight pixels at a time with AVX2, for the usual chip: the lights the frame's
 * constants, the Blinn model, the power unit's table (lut or lut_lerp), squaring or no specular
 * term, and formats whose sums fit 32 bits. Picked when the unit is set up (spanfx_shader_init sets u->kernel) and per
 * call from the material (shade256_fits); SPANFX_SHADE256=0 in the environment keeps the block
 * loops.
 *
 * The contract is shader.h's, the block loops' own: per light d = max(0, N'.L) and x =
 * max(0, N'.H) narrowed to uQ1.pf with the rounding mode and saturating at 1, y = x^n by the
 * power unit's method (power.h, spanfx_power_eval: lut table[(x + 2^(pf-k-1)) >> (pf-k)],
 * lut_lerp between table[x >> (pf-k)] and the next entry, squaring with each product truncated)
 * where N'.L > 0 (else 0), c = A 2^pf + sum D d + S y narrowed to sQ2.fo
 * with the rounding mode, saturating; each saturated d, each saturated x of a lit pixel and each
 * saturated colour counted once. The values stay 32 bits wide: N' and the vectors are sQ1.fu
 * with fu <= 13, so a dot product is below 2^30 in magnitude; the colour sum's bound (the
 * material's colours times 2^pf, and one rounding bias) is checked below 2^31 per call. Integer
 * operations only: the same codes and counts as the block loops (tests/c/test_blocks.c holds
 * spanfx_shader_run to a pixel-at-a-time reading of the contract with the kernel and without). */
#ifndef SPANFX_SHADE256_H
#define SPANFX_SHADE256_H

#include <stdint.h>

#include "kernels.h"
#include "quant.h"
#include "shader.h"

#if SPANFX_KERNELS
#define SPANFX_SHADE256 1

#define SHADE256_TARGET __attribute__((target("avx2,popcnt")))

/* Whether the unit's formats are those the kernel is exact for, on a processor with AVX2 */
static inline int spanfx_shade256_usable(const spanfx_shader_unit *u)
{
    if (u->phong || u->fu > 13 || u->cf + u->pf < u->fo) return 0;
    return spanfx_kernel_allowed("SPANFX_SHADE256") && spanfx_cpu_avx2();
}

/* Whether this call's lights, material and power unit are the kernel's: constant lights, the
 * table (lut, or lut_lerp with its interpolation's product (b - a) frac, below 2^(2 pf - k) in
 * magnitude, within 31 bits), squaring with pf <= 15 (its products at most 2^(2 pf)), or no
 * specular term, and the colour sum with its rounding bias below 2^31 */
static inline int shade256_fits(const spanfx_shader_unit *u, const spanfx_power_unit *pw,
                                const spanfx_material_regs *mat, const spanfx_light_vectors *lights)
{
    if (mat->has_specular && pw->method != SPANFX_POW_LUT &&
        !(pw->method == SPANFX_POW_LUT_LERP && 2 * pw->f - pw->k <= 31) &&
        !(pw->method == SPANFX_POW_SQUARING && pw->f <= 15))
        return 0;
    int64_t bound = INT64_C(1) << (u->cf + u->pf - u->fo);
    for (int ch = 0; ch < u->channels; ch++) {
        int64_t b = mat->ambient[ch] < 0 ? -mat->ambient[ch] : mat->ambient[ch];
        for (int k = 0; k < u->n_lights; k++) {
            if (lights && lights->lv[k][0]) return 0;
            const int64_t dc = mat->diffuse[k][ch], sc = mat->has_specular ? mat->specular[k][ch] : 0;
            b += (dc < 0 ? -dc : dc) + (sc < 0 ? -sc : sc);
            if (b > INT64_C(1) << 30) return 0;
        }
        if ((b << u->pf) + bound >= INT64_C(1) << 31) return 0;
    }
    return 1;
}

/* floor((v + bias) / 2^n) of the 32-bit lanes, n >= 0, with the rounding mode's bias: 2^(n-1)
 * - 1 + bit n of v (half even), 2^(n-1) (half up), 0 (trunc); v + bias below 2^31 */
SHADE256_TARGET __attribute__((always_inline)) static inline __m256i shade256_shr(__m256i v, int n, fx_round rnd)
{
    if (n == 0) return v;
    const __m128i s = _mm_cvtsi32_si128(n);
    if (rnd == FX_HALF_UP) v = _mm256_add_epi32(v, _mm256_set1_epi32(1 << (n - 1)));
    if (rnd == FX_HALF_EVEN)
        v = _mm256_add_epi32(_mm256_add_epi32(v, _mm256_set1_epi32((1 << (n - 1)) - 1)),
                             _mm256_and_si256(_mm256_srl_epi32(v, s), _mm256_set1_epi32(1)));
    return _mm256_sra_epi32(v, s);
}

/* max(0, v) of a dot product at 2 fu fraction bits, at pf bits (shader.c, positive_part) */
SHADE256_TARGET __attribute__((always_inline)) static inline __m256i shade256_positive(__m256i v, int fu2, int pf,
                                                                                      fx_round rnd)
{
    v = _mm256_max_epi32(v, _mm256_setzero_si256());
    return fu2 >= pf ? shade256_shr(v, fu2 - pf, rnd) : _mm256_sll_epi32(v, _mm_cvtsi32_si128(pf - fu2));
}

/* Eight pixels of N' (nrm, padded by the caller when the pixels run out) to their colours in
 * col[0 .. channels), sQ2.fo; returns the events of the lanes in `live` */

/* Whether a lit lane indexes the power table past its leading zeros: a group lit only where the
 * table is 0 (away from the highlight, most of a mesh) has y = 0 without reading it, and the
 * gather is the kernel's slowest instruction */
SHADE256_TARGET __attribute__((always_inline)) static inline int
shade256_table_used(__m256i lit, __m256i idx, int zeros)
{
    const __m256i used = _mm256_and_si256(lit, _mm256_cmpgt_epi32(idx, _mm256_set1_epi32(zeros - 1)));
    return !_mm256_testz_si256(used, used);
}

SHADE256_TARGET __attribute__((always_inline)) static inline unsigned
shade256_group(const spanfx_shader_unit *u, fx_round rnd, const spanfx_power_unit *pw, const spanfx_material_regs *mat,
               const int32_t *const nrm[3], __m256i col[3], unsigned live)
{
    const int pf = u->pf, fu2 = 2 * u->fu, nch = u->channels;
    const __m256i one = _mm256_set1_epi32(1 << pf), zero = _mm256_setzero_si256();
    const __m256i nx = _mm256_loadu_si256((const __m256i *)nrm[0]), ny = _mm256_loadu_si256((const __m256i *)nrm[1]),
                  nz = _mm256_loadu_si256((const __m256i *)nrm[2]);
    __m256i acc[3];
    unsigned events = 0;
    for (int ch = 0; ch < nch; ch++) acc[ch] = _mm256_set1_epi32((int32_t)(mat->ambient[ch] * (INT64_C(1) << pf)));
    for (int k = 0; k < u->n_lights; k++) {
#define DOT(V)                                                                                                    \
    _mm256_add_epi32(_mm256_add_epi32(_mm256_mullo_epi32(nx, _mm256_set1_epi32((int32_t)(V)[0])),                  \
                                      _mm256_mullo_epi32(ny, _mm256_set1_epi32((int32_t)(V)[1]))),                 \
                     _mm256_mullo_epi32(nz, _mm256_set1_epi32((int32_t)(V)[2])))
        const __m256i nl = DOT(u->L[k]);
        const __m256i dp = shade256_positive(nl, fu2, pf, rnd);
        const __m256i dsat = _mm256_cmpgt_epi32(dp, one);
        events += (unsigned)__builtin_popcount((unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(dsat)) & live);
        const __m256i d = _mm256_min_epi32(dp, one);
        __m256i y = zero;
        if (mat->has_specular) {
            const __m256i lit = _mm256_cmpgt_epi32(nl, zero);
            const __m256i xp = shade256_positive(DOT(u->H[k]), fu2, pf, rnd);
            const __m256i xsat = _mm256_and_si256(_mm256_cmpgt_epi32(xp, one), lit);
            events += (unsigned)__builtin_popcount((unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(xsat)) & live);
            const __m256i x = _mm256_min_epi32(xp, one);
            const int sh = pw->f - pw->k;
            const int *table = (const int *)pw->table;
            if (pw->method == SPANFX_POW_LUT) {
                const __m256i idx = _mm256_srl_epi32(_mm256_add_epi32(x, _mm256_set1_epi32(1 << (sh - 1))),
                                                     _mm_cvtsi32_si128(sh));
                y = shade256_table_used(lit, idx, pw->zeros) ? _mm256_i32gather_epi32(table, idx, 4) : zero;
            } else if (pw->method == SPANFX_POW_SQUARING) {
                /* square-and-multiply by the bits of the material's n, each product truncated
                 * to pf bits (spanfx_power_squaring) */
                const __m128i s = _mm_cvtsi32_si128(pw->f);
                __m256i p = one, base = x;
                for (int m = pw->n; m > 0; m >>= 1) {
                    if (m & 1) p = _mm256_srl_epi32(_mm256_mullo_epi32(p, base), s);
                    if (m > 1) base = _mm256_srl_epi32(_mm256_mullo_epi32(base, base), s);
                }
                y = p;
            } else {
                /* lut_lerp: a + ((b - a) frac) >> sh between entries i = x >> sh and i + 1; at
                 * x = 1 (i = 2^k) and where sh = 0, frac is 0 and the entry is the value */
                const __m128i s = _mm_cvtsi32_si128(sh);
                const __m256i i = _mm256_srl_epi32(x, s);
                const __m256i frac = _mm256_and_si256(x, _mm256_set1_epi32((1 << sh) - 1));
                const __m256i i1 = _mm256_min_epi32(_mm256_add_epi32(i, _mm256_set1_epi32(1)),
                                                    _mm256_set1_epi32(1 << pw->k));
                /* i <= i1: both entries 0 where i1 indexes a leading zero */
                if (shade256_table_used(lit, i1, pw->zeros)) {
                    const __m256i a = _mm256_i32gather_epi32(table, i, 4), b = _mm256_i32gather_epi32(table, i1, 4);
                    y = _mm256_add_epi32(a, _mm256_sra_epi32(_mm256_mullo_epi32(_mm256_sub_epi32(b, a), frac), s));
                }
            }
            y = _mm256_and_si256(y, lit);
        }
#undef DOT
        for (int ch = 0; ch < nch; ch++) {
            acc[ch] = _mm256_add_epi32(acc[ch], _mm256_mullo_epi32(d, _mm256_set1_epi32((int32_t)mat->diffuse[k][ch])));
            if (mat->has_specular)
                acc[ch] = _mm256_add_epi32(acc[ch], _mm256_mullo_epi32(y, _mm256_set1_epi32((int32_t)mat->specular[k][ch])));
        }
    }
    const int shift = u->cf + pf - u->fo;
    const __m256i hi = _mm256_set1_epi32((1 << (u->fo + 2)) - 1), lo = _mm256_set1_epi32(-(1 << (u->fo + 2)));
    for (int ch = 0; ch < nch; ch++) {
        const __m256i r = shade256_shr(acc[ch], shift, rnd);
        const __m256i above = _mm256_cmpgt_epi32(r, hi), below = _mm256_cmpgt_epi32(lo, r);
        events += (unsigned)__builtin_popcount(
            (unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(_mm256_or_si256(above, below))) & live);
        col[ch] = _mm256_max_epi32(_mm256_min_epi32(r, hi), lo);
    }
    return events;
}

SHADE256_TARGET __attribute__((always_inline)) static inline void shade256_store(int64_t *o, __m256i c)
{
    _mm256_storeu_si256((__m256i *)o, _mm256_cvtepi32_epi64(_mm256_castsi256_si128(c)));
    _mm256_storeu_si256((__m256i *)(o + 4), _mm256_cvtepi32_epi64(_mm256_extracti128_si256(c, 1)));
}

/* n pixels, the events added to *sat */
SHADE256_TARGET static inline void shade256_run(const spanfx_shader_unit *u, fx_round rnd, const spanfx_power_unit *pw,
                                                const spanfx_material_regs *mat, const int32_t *const nrm[3], int64_t n,
                                                int64_t *const out[3], uint64_t *sat)
{
    uint64_t events = 0;
    int64_t p = 0;
    __m256i col[3];
    for (; p + 8 <= n; p += 8) {
        const int32_t *const x[3] = {nrm[0] + p, nrm[1] + p, nrm[2] + p};
        events += shade256_group(u, rnd, pw, mat, x, col, 0xffu);
        for (int ch = 0; ch < u->channels; ch++) shade256_store(out[ch] + p, col[ch]);
    }
    if (p < n) {
        /* the last pixels, padded with copies of the first of them */
        int32_t xt[3][8];
        int64_t ot[8];
        for (int i = 0; i < 3; i++)
            for (int l = 0; l < 8; l++) xt[i][l] = nrm[i][p + (p + l < n ? l : 0)];
        const int32_t *const x[3] = {xt[0], xt[1], xt[2]};
        events += shade256_group(u, rnd, pw, mat, x, col, (1u << (n - p)) - 1u);
        for (int ch = 0; ch < u->channels; ch++) {
            shade256_store(ot, col[ch]);
            for (int l = 0; p + l < n; l++) out[ch][p + l] = ot[l];
        }
    }
    SPANFX_COUNT(*sat, events);
}

/* Whether the output quantiser q can take the kernel's colours in 32-bit lanes: the colour
 * sQ2.fo times 2^n - 1, with its rounding bias, below 2^31 */
static inline int shade256_quant_fits(const spanfx_shader_unit *u, const spanfx_quant_unit *q)
{
    return q->frac_bits == u->fo && q->frac_bits >= 1 && u->fo + 2 + q->out_bits <= 30;
}

/* shade256_run and the output quantiser in one pass (quant.h: code = round(c (2^n - 1) / 2^fo)
 * clamped to [0, 2^n - 1], each clamped value counted in *qsat): the codes into rgb, interleaved,
 * a grey chip's one code on all three channels, as spanfx_quant_rgb writes them */
SHADE256_TARGET static inline void shade256_codes_run(const spanfx_shader_unit *u, fx_round rnd,
                                                      const spanfx_power_unit *pw, const spanfx_material_regs *mat,
                                                      const int32_t *const nrm[3], int64_t n,
                                                      const spanfx_quant_unit *q, uint16_t *rgb, uint64_t *sat,
                                                      uint64_t *qsat)
{
    const int nch = u->channels, ob = q->out_bits, fb = q->frac_bits;
    const __m256i cmax = _mm256_set1_epi32((int32_t)q->max_code), zero = _mm256_setzero_si256();
    uint64_t events = 0, qevents = 0;
    for (int64_t p = 0; p < n; p += 8) {
        const int live_n = n - p < 8 ? (int)(n - p) : 8;
        const unsigned live = (1u << live_n) - 1u;
        int32_t xt[3][8];
        const int32_t *x[3] = {nrm[0] + p, nrm[1] + p, nrm[2] + p};
        if (live_n < 8) {
            /* the last pixels, padded with copies of the first of them */
            for (int i = 0; i < 3; i++) {
                for (int l = 0; l < 8; l++) xt[i][l] = nrm[i][p + (l < live_n ? l : 0)];
                x[i] = xt[i];
            }
        }
        __m256i col[3];
        events += shade256_group(u, rnd, pw, mat, x, col, live);
        uint16_t code[3][8];
        for (int ch = 0; ch < nch; ch++) {
            const __m256i t = _mm256_sub_epi32(_mm256_sll_epi32(col[ch], _mm_cvtsi32_si128(ob)), col[ch]);
            const __m256i r = shade256_shr(t, fb, q->rnd);
            const __m256i over = _mm256_or_si256(_mm256_cmpgt_epi32(zero, r), _mm256_cmpgt_epi32(r, cmax));
            qevents += (unsigned)__builtin_popcount((unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(over)) & live);
            const __m256i c = _mm256_max_epi32(_mm256_min_epi32(r, cmax), zero);
            _mm_storeu_si128((__m128i *)code[ch], _mm_packus_epi32(_mm256_castsi256_si128(c), _mm256_extracti128_si256(c, 1)));
        }
        const uint16_t *c1 = code[nch > 1 ? 1 : 0], *c2 = code[nch > 1 ? 2 : 0];
        uint16_t *o = rgb + 3 * p;
        for (int l = 0; l < live_n; l++) {
            o[3 * l] = code[0][l];
            o[3 * l + 1] = c1[l];
            o[3 * l + 2] = c2[l];
        }
    }
    SPANFX_COUNT(*sat, events);
    SPANFX_COUNT(*qsat, qevents);
}
#else
#define SPANFX_SHADE256 0
#endif

#endif
