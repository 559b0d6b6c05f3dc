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

/* Whether a lit lane indexes the power table past its leading zeros: a group lit only where the
 * table is 0 (away from the highlight, most of a mesh) has y = 0 without reading it, and the
 * gather is the kernel's slowest instruction */
SHADE256_TARGET __attribute__((always_inline)) static inline int
shade256_table_used(__m256i lit, __m256i idx, int zeros)
{
    const __m256i used = _mm256_and_si256(lit, _mm256_cmpgt_epi32(idx, _mm256_set1_epi32(zeros - 1)));
    return !_mm256_testz_si256(used, used);
}

/* An event mask's live lanes added to the per-lane counts *ev (a true lane is -1): counted in
 * the vector unit and summed once a call, since a mask moved to a general register per event
 * kind and group cost more than the dot products */
SHADE256_TARGET __attribute__((always_inline)) static inline void shade256_count(__m256i *ev, __m256i mask, __m256i live)
{
    *ev = _mm256_sub_epi32(*ev, _mm256_and_si256(mask, live));
}

/* The sum of the per-lane counts, each below 2^31 (a call counts at most a few events a pixel) */
SHADE256_TARGET __attribute__((always_inline)) static inline uint64_t shade256_total(__m256i ev)
{
    _Alignas(32) uint32_t l[8];
    _mm256_store_si256((__m256i *)l, ev);
    uint64_t t = 0;
    for (int i = 0; i < 8; i++) t += l[i];
    return t;
}

/* Eight pixels of N' (nrm, padded by the caller when the pixels run out) to their colours in
 * col[0 .. nch), sQ2.fo, the events of the lanes in `live` (all ones or zeros) added to *ev.
 * nch, nl, spec and method are the unit's channels and lights, the material's specular term and
 * the power unit's method, passed apart so that a caller naming them as constants gets a body
 * without their loops and branches. */
SHADE256_TARGET __attribute__((always_inline)) static inline void
shade256_group(const spanfx_shader_unit *u, fx_round rnd, const spanfx_power_unit *pw, const spanfx_material_regs *mat,
               const int32_t *const nrm[3], __m256i col[3], __m256i live, __m256i *ev, int nch, int nl, int spec,
               spanfx_power_method method)
{
    const int pf = u->pf, fu2 = 2 * u->fu;
    const __m256i one = _mm256_set1_epi32(1 << pf), zero = _mm256_setzero_si256();
    const __m256i nx = _mm256_loadu_si256((const __m256i *)nrm[0]), ny = _mm256_loadu_si256((const __m256i *)nrm[1]),
                  nz = _mm256_loadu_si256((const __m256i *)nrm[2]);
    __m256i acc[3];
    for (int ch = 0; ch < nch; ch++) acc[ch] = _mm256_set1_epi32((int32_t)(mat->ambient[ch] * (INT64_C(1) << pf)));
    for (int k = 0; k < nl; k++) {
#define DOT(V)                                                                                                    \
    _mm256_add_epi32(_mm256_add_epi32(_mm256_mullo_epi32(nx, _mm256_set1_epi32((int32_t)(V)[0])),                  \
                                      _mm256_mullo_epi32(ny, _mm256_set1_epi32((int32_t)(V)[1]))),                 \
                     _mm256_mullo_epi32(nz, _mm256_set1_epi32((int32_t)(V)[2])))
        const __m256i nl_dot = DOT(u->L[k]);
        const __m256i dp = shade256_positive(nl_dot, fu2, pf, rnd);
        shade256_count(ev, _mm256_cmpgt_epi32(dp, one), live);
        const __m256i d = _mm256_min_epi32(dp, one);
        __m256i y = zero;
        if (spec) {
            const __m256i lit = _mm256_cmpgt_epi32(nl_dot, zero);
            const __m256i xp = shade256_positive(DOT(u->H[k]), fu2, pf, rnd);
            shade256_count(ev, _mm256_and_si256(_mm256_cmpgt_epi32(xp, one), lit), live);
            const __m256i x = _mm256_min_epi32(xp, one);
            const int sh = pw->f - pw->k;
            const int *table = (const int *)pw->table;
            if (method == SPANFX_POW_LUT) {
                const __m256i idx = _mm256_srl_epi32(_mm256_add_epi32(x, _mm256_set1_epi32(1 << (sh - 1))),
                                                     _mm_cvtsi32_si128(sh));
                y = shade256_table_used(lit, idx, pw->zeros) ? _mm256_i32gather_epi32(table, idx, 4) : zero;
            } else if (method == SPANFX_POW_SQUARING) {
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
            if (spec)
                acc[ch] = _mm256_add_epi32(acc[ch], _mm256_mullo_epi32(y, _mm256_set1_epi32((int32_t)mat->specular[k][ch])));
        }
    }
    const int shift = u->cf + pf - u->fo;
    const __m256i hi = _mm256_set1_epi32((1 << (u->fo + 2)) - 1), lo = _mm256_set1_epi32(-(1 << (u->fo + 2)));
    for (int ch = 0; ch < nch; ch++) {
        const __m256i r = shade256_shr(acc[ch], shift, rnd);
        shade256_count(ev, _mm256_or_si256(_mm256_cmpgt_epi32(r, hi), _mm256_cmpgt_epi32(lo, r)), live);
        col[ch] = _mm256_max_epi32(_mm256_min_epi32(r, hi), lo);
    }
}

/* The live-lane mask of the first n lanes, n in [0, 8] */
SHADE256_TARGET __attribute__((always_inline)) static inline __m256i shade256_live(int64_t n)
{
    return _mm256_cmpgt_epi32(_mm256_set1_epi32((int32_t)n), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
}

SHADE256_TARGET __attribute__((always_inline)) static inline void shade256_store(int64_t *o, __m256i c)
{
    _mm256_storeu_si256((__m256i *)o, _mm256_cvtepi32_epi64(_mm256_castsi256_si128(c)));
    _mm256_storeu_si256((__m256i *)(o + 4), _mm256_cvtepi32_epi64(_mm256_extracti128_si256(c, 1)));
}

/* The last live_n (< 8) pixels from p of nrm to xt, padded with copies of the first of them: the
 * padded lanes shade a valid pixel, and shade256_live masks their events out of the counts */
static inline void shade256_pad(const int32_t *const nrm[3], int64_t p, int64_t live_n, int32_t xt[3][8])
{
    for (int i = 0; i < 3; i++)
        for (int l = 0; l < 8; l++) xt[i][l] = nrm[i][p + (l < live_n ? l : 0)];
}

/* n pixels, the events added to *sat */
SHADE256_TARGET static inline void shade256_run(const spanfx_shader_unit *u, fx_round rnd, const spanfx_power_unit *pw,
                                                const spanfx_material_regs *mat, const int32_t *const nrm[3], int64_t n,
                                                int64_t *const out[3], uint64_t *sat)
{
    const int nch = u->channels, nl = u->n_lights, spec = mat->has_specular;
    const __m256i all = _mm256_set1_epi32(-1);
    __m256i ev = _mm256_setzero_si256(), col[3];
    int64_t p = 0;
    for (; p + 8 <= n; p += 8) {
        const int32_t *const x[3] = {nrm[0] + p, nrm[1] + p, nrm[2] + p};
        shade256_group(u, rnd, pw, mat, x, col, all, &ev, nch, nl, spec, pw->method);
        for (int ch = 0; ch < nch; ch++) shade256_store(out[ch] + p, col[ch]);
    }
    if (p < n) {
        int32_t xt[3][8];
        int64_t ot[8];
        shade256_pad(nrm, p, n - p, xt);
        const int32_t *const x[3] = {xt[0], xt[1], xt[2]};
        shade256_group(u, rnd, pw, mat, x, col, shade256_live(n - p), &ev, nch, nl, spec, pw->method);
        for (int ch = 0; ch < nch; ch++) {
            shade256_store(ot, col[ch]);
            for (int l = 0; p + l < n; l++) out[ch][p + l] = ot[l];
        }
    }
    SPANFX_COUNT(*sat, shade256_total(ev));
}

/* Whether the output quantiser q can take the kernel's colours in 32-bit lanes: the colour
 * sQ2.fo times 2^n - 1, with its rounding bias, below 2^31 */
static inline int shade256_quant_fits(const spanfx_shader_unit *u, const spanfx_quant_unit *q)
{
    return q->frac_bits == u->fo && q->frac_bits >= 1 && u->fo + 2 + q->out_bits <= 30;
}

/* Byte b of the shuffle that moves channel c's codes to their places in the v-th 16 bytes of
 * eight interleaved pixels (code o = 8 v + b / 2 of 24 is pixel o / 3's channel o % 3; -128 a
 * byte of another channel's) */
#define SHADE256_IL(v, c, b) \
    (char)((8 * (v) + (b) / 2) % 3 == (c) ? 2 * ((8 * (v) + (b) / 2) / 3) + (b) % 2 : -128)
#define SHADE256_IL_MASK(v, c)                                                                                    \
    _mm_setr_epi8(SHADE256_IL(v, c, 0), SHADE256_IL(v, c, 1), SHADE256_IL(v, c, 2), SHADE256_IL(v, c, 3),          \
                  SHADE256_IL(v, c, 4), SHADE256_IL(v, c, 5), SHADE256_IL(v, c, 6), SHADE256_IL(v, c, 7),          \
                  SHADE256_IL(v, c, 8), SHADE256_IL(v, c, 9), SHADE256_IL(v, c, 10), SHADE256_IL(v, c, 11),        \
                  SHADE256_IL(v, c, 12), SHADE256_IL(v, c, 13), SHADE256_IL(v, c, 14), SHADE256_IL(v, c, 15))

/* Eight pixels' codes, eight to a channel, to o[0 .. 24) as r g b r g b ... */
SHADE256_TARGET __attribute__((always_inline)) static inline void shade256_interleave(uint16_t *o, __m128i r, __m128i g,
                                                                                     __m128i b)
{
#define SHADE256_IL_PART(v)                                                                                       \
    _mm_or_si128(_mm_or_si128(_mm_shuffle_epi8(r, SHADE256_IL_MASK(v, 0)), _mm_shuffle_epi8(g, SHADE256_IL_MASK(v, 1))), \
                 _mm_shuffle_epi8(b, SHADE256_IL_MASK(v, 2)))
    _mm_storeu_si128((__m128i *)o, SHADE256_IL_PART(0));
    _mm_storeu_si128((__m128i *)(o + 8), SHADE256_IL_PART(1));
    _mm_storeu_si128((__m128i *)(o + 16), SHADE256_IL_PART(2));
#undef SHADE256_IL_PART
}

/* Eight pixels' colours to their codes, eight to a channel (a grey chip's one code in all
 * three), the clamped lanes of `live` added to *qev */
SHADE256_TARGET __attribute__((always_inline)) static inline void
shade256_quantise(const spanfx_quant_unit *q, const __m256i col[3], int nch, __m256i live, __m256i *qev, __m128i code[3])
{
    const __m256i cmax = _mm256_set1_epi32((int32_t)q->max_code), zero = _mm256_setzero_si256();
    for (int ch = 0; ch < nch; ch++) {
        const __m256i t = _mm256_sub_epi32(_mm256_sll_epi32(col[ch], _mm_cvtsi32_si128(q->out_bits)), col[ch]);
        const __m256i r = shade256_shr(t, q->frac_bits, q->rnd);
        shade256_count(qev, _mm256_or_si256(_mm256_cmpgt_epi32(zero, r), _mm256_cmpgt_epi32(r, cmax)), live);
        const __m256i c = _mm256_max_epi32(_mm256_min_epi32(r, cmax), zero);
        code[ch] = _mm_packus_epi32(_mm256_castsi256_si128(c), _mm256_extracti128_si256(c, 1));
    }
    for (int ch = nch; ch < 3; ch++) code[ch] = code[0];
}

/* shade256_codes_run's body, for the channels, lights, specular term and power method given */
SHADE256_TARGET __attribute__((always_inline)) static inline void
shade256_codes_body(const spanfx_shader_unit *u, fx_round rnd, const spanfx_power_unit *pw,
                    const spanfx_material_regs *mat, const int32_t *const nrm[3], int64_t n, const spanfx_quant_unit *q,
                    uint16_t *rgb, uint64_t *sat, uint64_t *qsat, int nch, int nl, int spec, spanfx_power_method method)
{
    const __m256i all = _mm256_set1_epi32(-1);
    __m256i ev = _mm256_setzero_si256(), qev = _mm256_setzero_si256(), col[3];
    __m128i code[3];
    int64_t p = 0;
    for (; p + 8 <= n; p += 8) {
        const int32_t *const x[3] = {nrm[0] + p, nrm[1] + p, nrm[2] + p};
        shade256_group(u, rnd, pw, mat, x, col, all, &ev, nch, nl, spec, method);
        shade256_quantise(q, col, nch, all, &qev, code);
        shade256_interleave(rgb + 3 * p, code[0], code[1], code[2]);
    }
    if (p < n) {
        const int64_t live_n = n - p;
        int32_t xt[3][8];
        shade256_pad(nrm, p, live_n, xt);
        const int32_t *const x[3] = {xt[0], xt[1], xt[2]};
        const __m256i live = shade256_live(live_n);
        shade256_group(u, rnd, pw, mat, x, col, live, &ev, nch, nl, spec, method);
        shade256_quantise(q, col, nch, live, &qev, code);
        uint16_t ot[24];
        shade256_interleave(ot, code[0], code[1], code[2]);
        for (int64_t l = 0; l < 3 * live_n; l++) rgb[3 * p + l] = ot[l];
    }
    SPANFX_COUNT(*sat, shade256_total(ev));
    SPANFX_COUNT(*qsat, shade256_total(qev));
}

/* shade256_run and the output quantiser in one pass (quant.h: code = round(c (2^n - 1) / 2^fo)
 * clamped to [0, 2^n - 1], each clamped value counted in *qsat): the codes into rgb, interleaved,
 * a grey chip's one code on all three channels, as spanfx_quant_rgb writes them. The body is
 * built for a grey chip and a colour one (whose one code array and three differ in the
 * interleaving, where a channel count known only at run time cost the grey full-screen frame a
 * third of its speed), and for each of them with one light and the power table (the usual Phong
 * design) apart. */
SHADE256_TARGET static inline void shade256_codes_run(const spanfx_shader_unit *u, fx_round rnd,
                                                      const spanfx_power_unit *pw, const spanfx_material_regs *mat,
                                                      const int32_t *const nrm[3], int64_t n,
                                                      const spanfx_quant_unit *q, uint16_t *rgb, uint64_t *sat,
                                                      uint64_t *qsat)
{
    const int usual = u->n_lights == 1 && mat->has_specular && pw->method == SPANFX_POW_LUT;
    if (u->channels == 3) {
        if (usual)
            shade256_codes_body(u, rnd, pw, mat, nrm, n, q, rgb, sat, qsat, 3, 1, 1, SPANFX_POW_LUT);
        else
            shade256_codes_body(u, rnd, pw, mat, nrm, n, q, rgb, sat, qsat, 3, u->n_lights, mat->has_specular,
                                pw->method);
    } else if (usual) {
        shade256_codes_body(u, rnd, pw, mat, nrm, n, q, rgb, sat, qsat, 1, 1, 1, SPANFX_POW_LUT);
    } else {
        shade256_codes_body(u, rnd, pw, mat, nrm, n, q, rgb, sat, qsat, 1, u->n_lights, mat->has_specular, pw->method);
    }
}
#else
#define SPANFX_SHADE256 0
#endif

#endif
