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
 * wide and each product 32 x 32 -> 64: normalise.c's note on the block stages. AVX2 has no
 * 64-bit arithmetic shift, so the scaling shifts N_i R + 2^62 logically and takes 2^(62 - sh)
 * off (|N_i R| < 2^59, sh <= 54: the same floor). bitlen(S') comes from the exponent of S' as
 * a float, exact for S' < 2^24 (fs <= 22). Integer operations only otherwise: the same codes
 * as the block loops (tests/c/test_blocks.c holds spanfx_norm_run to a pixel-at-a-time reading
 * of the contract with the kernel and without). */
#ifndef SPANFX_NORM256_H
#define SPANFX_NORM256_H

#include <stdint.h>

#include "kernels.h"
#include "normalise.h"

#if SPANFX_KERNELS
#define SPANFX_NORM256 1

#define NORM256_TARGET __attribute__((target("avx2,popcnt")))

/* Whether the unit's formats are those the kernel is exact for (above), on a processor with
 * AVX2; `up` is norm_loop's exact pre-scaling of R */
static inline int spanfx_norm256_usable(const spanfx_norm_unit *u, int up)
{
    if (u->method != SPANFX_NORM_LUT && u->method != SPANFX_NORM_LUT_LERP && u->method != SPANFX_NORM_LUT_NR) return 0;
    if (u->fs > 22 || u->fn > 28 || u->fr + 3 + up > 30 || 2 * u->fn < u->fs) return 0;
    return spanfx_kernel_allowed("SPANFX_NORM256") && spanfx_cpu_avx2();
}

/* The unsigned lanes' products a b, each shifted right by s, for results below 2^32 */
NORM256_TARGET __attribute__((always_inline)) static inline __m256i norm256_mul_shr(__m256i a, __m256i b, __m128i s)
{
    const __m256i e = _mm256_srl_epi64(_mm256_mul_epu32(a, b), s);
    const __m256i o = _mm256_srl_epi64(_mm256_mul_epu32(_mm256_srli_epi64(a, 32), _mm256_srli_epi64(b, 32)), s);
    return _mm256_blend_epi32(e, _mm256_slli_epi64(o, 32), 0xAA);
}

/* floor((p + bias) / 2^sh) for the 64-bit lanes p (|p| < 2^59), sh in [1, 62], with rounding
 * bias 2^(sh-1) - 1 + bit sh of p (half even), 2^(sh-1) (half up) or 0 (trunc), clamped to
 * [lo, hi]; the lanes that clamped are set in *clamped */
NORM256_TARGET __attribute__((always_inline)) static inline __m256i
norm256_round(__m256i p, __m256i sh, fx_round rnd, __m256i lo, __m256i hi, __m256i *clamped)
{
    const __m256i one = _mm256_set1_epi64x(1), off = _mm256_set1_epi64x(INT64_C(1) << 62);
    __m256i w = _mm256_add_epi64(p, off);
    if (rnd != FX_TRUNC) {
        w = _mm256_add_epi64(w, _mm256_sllv_epi64(one, _mm256_sub_epi64(sh, one)));
        if (rnd == FX_HALF_EVEN)
            w = _mm256_add_epi64(_mm256_sub_epi64(w, one), _mm256_and_si256(_mm256_srlv_epi64(p, sh), one));
    }
    const __m256i t = _mm256_sub_epi64(_mm256_srlv_epi64(w, sh), _mm256_srlv_epi64(off, sh));
    const __m256i above = _mm256_cmpgt_epi64(t, hi), below = _mm256_cmpgt_epi64(lo, t);
    *clamped = _mm256_or_si256(*clamped, _mm256_or_si256(above, below));
    return _mm256_blendv_epi8(_mm256_blendv_epi8(t, hi, above), lo, below);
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
    __m256i ilo, ihi, shi, olo, ohi; /* the input, N.N and output formats' bounds, 64-bit lanes */
    __m256i tab[8];                  /* the table in runs of eight, when it has at most 64 entries */
    int nrun, use_tab, up, base;
} norm256_consts;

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

/* Eight pixels: the registers x[i][0..8) -> o[i][0..8). Sets lanes of *bad where a register lies
 * outside sQ1.fn, N.N outside uQ2.fs or an output saturates (the block loops clamp and count
 * such pixels; the lanes' codes here are then meaningless, but every table index stays inside
 * the table). Returns the mask of the lanes with S = 0. No branch on the data: the groups of a
 * block overlap in the pipeline. */
NORM256_TARGET __attribute__((always_inline)) static inline unsigned
norm256_group(const spanfx_norm_unit *u, fx_round rnd, const norm256_consts *kc, const int64_t *const x[3],
              int32_t *const o[3], __m256i *bad)
{
    const int fr = u->fr, g = fr + 2, k = u->k;
    const __m256i zero = _mm256_setzero_si256();
    __m256i va[3], vb[3], sa = zero, sb = zero, outside = *bad;
    for (int i = 0; i < 3; i++) {
        va[i] = _mm256_loadu_si256((const __m256i *)x[i]);
        vb[i] = _mm256_loadu_si256((const __m256i *)(x[i] + 4));
        outside = _mm256_or_si256(outside, _mm256_or_si256(_mm256_cmpgt_epi64(va[i], kc->ihi),
                                                           _mm256_cmpgt_epi64(kc->ilo, va[i])));
        outside = _mm256_or_si256(outside, _mm256_or_si256(_mm256_cmpgt_epi64(vb[i], kc->ihi),
                                                           _mm256_cmpgt_epi64(kc->ilo, vb[i])));
        /* inside sQ1.fn (at most 30 bits) a register is its low 32 bits, signed */
        sa = _mm256_add_epi64(sa, _mm256_mul_epi32(va[i], va[i]));
        sb = _mm256_add_epi64(sb, _mm256_mul_epi32(vb[i], vb[i]));
    }
    const __m128i sq = _mm_cvtsi32_si128(2 * u->fn - u->fs);
    sa = _mm256_srl_epi64(sa, sq);
    sb = _mm256_srl_epi64(sb, sq);
    outside = _mm256_or_si256(outside, _mm256_or_si256(_mm256_cmpgt_epi64(sa, kc->shi), _mm256_cmpgt_epi64(sb, kc->shi)));
    const __m256i S = norm256_pack(sa, sb);
    const __m256i degenerate = _mm256_cmpeq_epi32(S, zero);
    const __m256i Sr = _mm256_max_epi32(S, _mm256_set1_epi32(1));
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
    R = _mm256_andnot_si256(degenerate, _mm256_slli_epi32(R, kc->up));
    /* sh = base + q + up per pixel; R and sh as 64-bit lanes of pixels 0-3 and 4-7 */
    const __m256i sh = _mm256_add_epi32(_mm256_srli_epi32(q2, 1), _mm256_set1_epi32(kc->base + kc->up));
    const __m256i sh_a = _mm256_cvtepu32_epi64(_mm256_castsi256_si128(sh)),
                  sh_b = _mm256_cvtepu32_epi64(_mm256_extracti128_si256(sh, 1));
    const __m256i R_a = _mm256_cvtepu32_epi64(_mm256_castsi256_si128(R)),
                  R_b = _mm256_cvtepu32_epi64(_mm256_extracti128_si256(R, 1));
    for (int i = 0; i < 3; i++) {
        const __m256i ta = norm256_round(_mm256_mul_epi32(va[i], R_a), sh_a, rnd, kc->olo, kc->ohi, &outside);
        const __m256i tb = norm256_round(_mm256_mul_epi32(vb[i], R_b), sh_b, rnd, kc->olo, kc->ohi, &outside);
        _mm256_storeu_si256((__m256i *)o[i], norm256_pack(ta, tb));
    }
    *bad = outside;
    return (unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(degenerate));
}

/* Pixels [p0, p0 + m) of the block loops' registers `in` into out, m <= 256, the input format
 * [ilo, ihi], N.N's largest code shi and the output format [olo, ohi]; the degenerate pixels
 * are added to *degenerate. Returns 1, having counted nothing, when a pixel needs a clamp or a
 * count the kernel does not make (a register outside sQ1.fn, N.N or an output saturating): the
 * block loops then draw and count the block, with the same codes. */
NORM256_TARGET static int norm256_block(const spanfx_norm_unit *u, fx_round rnd, const int64_t *const in[3], int64_t p0,
                                        int m, int32_t *const out[3], int up, int base, int64_t ilo, int64_t ihi,
                                        int64_t shi, int64_t olo, int64_t ohi, uint64_t *degenerate)
{
    norm256_consts kc;
    kc.ilo = _mm256_set1_epi64x(ilo);
    kc.ihi = _mm256_set1_epi64x(ihi);
    kc.shi = _mm256_set1_epi64x(shi);
    kc.olo = _mm256_set1_epi64x(olo);
    kc.ohi = _mm256_set1_epi64x(ohi);
    kc.up = up;
    kc.base = base;
    kc.nrun = (u->lut_entries + 7) / 8;
    kc.use_tab = kc.nrun <= 8;
    if (kc.use_tab)
        for (int c = 0; c < kc.nrun; c++) {
            int32_t e[8];
            for (int l = 0; l < 8; l++) e[l] = 8 * c + l < u->lut_entries ? (int32_t)u->lut[8 * c + l] : 0;
            kc.tab[c] = _mm256_loadu_si256((const __m256i *)e);
        }
    __m256i bad = _mm256_setzero_si256();
    uint64_t degen = 0;
    int p = 0;
    for (; p + 8 <= m; p += 8) {
        const int64_t *const x[3] = {in[0] + p0 + p, in[1] + p0 + p, in[2] + p0 + p};
        int32_t *const o[3] = {out[0] + p0 + p, out[1] + p0 + p, out[2] + p0 + p};
        degen += (uint64_t)__builtin_popcount(norm256_group(u, rnd, &kc, x, o, &bad));
    }
    if (p < m) {
        /* the last pixels, padded with copies of the first of them */
        int64_t xt[3][8];
        int32_t ot[3][8];
        for (int i = 0; i < 3; i++)
            for (int l = 0; l < 8; l++) xt[i][l] = in[i][p0 + p + (p + l < m ? l : 0)];
        const int64_t *const x[3] = {xt[0], xt[1], xt[2]};
        int32_t *const o[3] = {ot[0], ot[1], ot[2]};
        degen += (uint64_t)__builtin_popcount(norm256_group(u, rnd, &kc, x, o, &bad) & ((1u << (m - p)) - 1u));
        for (int i = 0; i < 3; i++)
            for (int l = 0; p + l < m; l++) out[i][p0 + p + l] = ot[i][l];
    }
    if (!_mm256_testz_si256(bad, bad)) return 1;
    *degenerate += degen;
    return 0;
}
#else
#define SPANFX_NORM256 0
#endif

#endif
