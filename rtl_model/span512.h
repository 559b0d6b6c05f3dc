/* The fit row loop's span (engine.c, fit_rows_loop) eight fragments at a time, on processors
 * with AVX-512 (F, BW, VL, DQ) and BMI2, picked when the frame starts (spanfx_span512_usable).
 *
 * The contract is the scalar loop's: fragment k of the span has z = zv + k gz and colour sums
 * t_c = t_c + k G_c (modulo 2^64, exact where rows_fit admitted the rows), its z code the
 * round-half-even narrowing of z by `shift` bits (shift >= 1), its colour codes t_c >> f; it
 * passes the depth test of compare `func` (depth.h, spanfx_depth_pass) against zb[k], and a
 * passing fragment writes its code to zb[k], prim to ids[k] and its three codes to
 * rgb[3k .. 3k + 2]. The fragments of a span are distinct pixels, so eight at once are the
 * eight in turn. Returns how many passed. Integer operations only: the same frame as the
 * scalar loop (tests/test_bitexact.py builds without it, -DSPANFX_PORTABLE; tests/c/
 * test_span_kernels.c holds the kernel to this contract fragment by fragment). */
#ifndef SPANFX_SPAN512_H
#define SPANFX_SPAN512_H

#include <stdint.h>

#include "kernels.h"

#if SPANFX_KERNELS
#define SPANFX_SPAN512 1

/* A primitive's steps across a span, for its rows: lane k of each is k steps (modulo 2^64),
 * and a step of eight (the AVX2 kernel, span256.h, reads lanes 0-3 and 4-7 as two vectors). */
typedef struct span512_steps {
    uint64_t lane[4][8]; /* z, then the three colour sums */
    uint64_t eight[4];
} span512_steps;

static inline void spanfx_span512_steps(span512_steps *st, int64_t gz, const uint64_t *g)
{
    for (int c = 0; c < 4; c++) {
        const uint64_t step = c == 0 ? (uint64_t)gz : g[c - 1];
        for (int k = 0; k < 8; k++) st->lane[c][k] = step * (uint64_t)k;
        st->eight[c] = step << 3;
    }
}

#define SPAN512_TARGET __attribute__((target("avx512f,avx512bw,avx512vl,avx512dq,bmi2,popcnt")))

/* SPANFX_SPAN512=0 in the environment keeps the scalar loop: the tests draw with both */
static inline int spanfx_span512_usable(void)
{
    if (!spanfx_kernel_allowed("SPANFX_SPAN512")) return 0;
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("bmi2");
}

SPAN512_TARGET __attribute__((always_inline)) static inline uint64_t
span512_loop(int func, int clamp, int nc, int64_t n, int64_t zv, const span512_steps *st, int shift, const uint64_t *t,
             int f, int64_t max, int32_t *zb, int32_t *ids, int32_t prim, uint16_t *rgb, uint64_t *clamped)
{
    __m512i Z = _mm512_add_epi64(_mm512_set1_epi64(zv), _mm512_loadu_si512(st->lane[0]));
    const __m512i Z8 = _mm512_set1_epi64((int64_t)st->eight[0]);
    __m512i T[3], G8[3];
    for (int c = 0; c < 3; c++) {
        T[c] = _mm512_add_epi64(_mm512_set1_epi64((int64_t)t[c]), _mm512_loadu_si512(st->lane[c + 1]));
        G8[c] = _mm512_set1_epi64((int64_t)st->eight[c + 1]);
    }
    const __m128i zs = _mm_cvtsi32_si128(shift), fs = _mm_cvtsi32_si128(f);
    const __m512i one = _mm512_set1_epi64(1), halfm1 = _mm512_set1_epi64((int64_t)((UINT64_C(1) << (shift - 1)) - 1));
    const __m256i pid = _mm256_set1_epi32(prim);
    /* word 3k + c of the pixels' interleaved codes is channel c's word k (r, g, b at 0, 8, 16) */
    const __m512i inter = _mm512_set_epi16(0, 0, 0, 0, 0, 0, 0, 0, 23, 15, 7, 22, 14, 6, 21, 13, 5, 20, 12, 4, 19, 11, 3,
                                           18, 10, 2, 17, 9, 1, 16, 8, 0);
    const __m512i zero = _mm512_setzero_si512(), vmax = _mm512_set1_epi64(max);
    uint64_t passed = 0, nclamped = 0;
    for (int64_t k = 0; k < n; k += 8) {
        const __mmask8 m = n - k >= 8 ? (__mmask8)0xFF : (__mmask8)((1u << (n - k)) - 1u);
        /* round half even: floor((z + 2^(shift-1) - 1 + bit shift of z) / 2^shift) */
        const __m512i odd = _mm512_and_si512(_mm512_srl_epi64(Z, zs), one);
        const __m512i zc = _mm512_sra_epi64(_mm512_add_epi64(_mm512_add_epi64(Z, halfm1), odd), zs);
        const __m512i old = _mm512_cvtepi32_epi64(_mm256_maskz_loadu_epi32(m, zb + k));
        const __mmask8 p = func == 0   ? _mm512_mask_cmplt_epi64_mask(m, zc, old)
                           : func == 1 ? _mm512_mask_cmple_epi64_mask(m, zc, old)
                           : func == 2 ? _mm512_mask_cmpgt_epi64_mask(m, zc, old)
                           : func == 3 ? _mm512_mask_cmpge_epi64_mask(m, zc, old)
                                       : m;
        _mm512_mask_cvtepi64_storeu_epi32(zb + k, p, zc);
        _mm256_mask_storeu_epi32(ids + k, p, pid);
        __m512i code[3];
        for (int c = 0; c < 3; c++) {
            if (!clamp) {
                code[c] = _mm512_srl_epi64(T[c], fs);
                continue;
            }
            /* floor(t / 2^f) clamped to [0, max], each clamped value of a colour channel
             * counted, every fragment's (the channel once on a grey chip) */
            const __m512i r = _mm512_sra_epi64(T[c], fs);
            if (c < nc)
                nclamped += (uint64_t)__builtin_popcount(
                    (unsigned)(_mm512_mask_cmplt_epi64_mask(m, r, zero) | _mm512_mask_cmpgt_epi64_mask(m, r, vmax)));
            code[c] = _mm512_min_epi64(_mm512_max_epi64(r, zero), vmax);
        }
        const __m128i r16 = _mm512_cvtepi64_epi16(code[0]);
        const __m128i g16 = _mm512_cvtepi64_epi16(code[1]);
        const __m128i b16 = _mm512_cvtepi64_epi16(code[2]);
        const __m512i rgb3 = _mm512_inserti64x2(_mm512_inserti64x2(_mm512_castsi128_si512(r16), g16, 1), b16, 2);
        /* pixel k's bit spread to words 3k, 3k + 1, 3k + 2 */
        const __mmask32 m3 = (__mmask32)(_pdep_u32((uint32_t)p, 0x249249u) * 7u);
        _mm512_mask_storeu_epi16(rgb + 3 * k, m3, _mm512_permutexvar_epi16(inter, rgb3));
        passed += (uint64_t)__builtin_popcount((unsigned)p);
        Z = _mm512_add_epi64(Z, Z8);
        for (int c = 0; c < 3; c++) T[c] = _mm512_add_epi64(T[c], G8[c]);
    }
    if (clamp) *clamped += nclamped;
    return passed;
}

/* not always_inline: the row loop's versions for other processors keep a call they never make */
SPAN512_TARGET static inline uint64_t
spanfx_span512(int func, int clamp, int nc, int64_t n, int64_t zv, const span512_steps *st, int shift, const uint64_t *t,
               int f, int64_t max, int32_t *zb, int32_t *ids, int32_t prim, uint16_t *rgb, uint64_t *clamped)
{
    return span512_loop(func, clamp, nc, n, zv, st, shift, t, f, max, zb, ids, prim, rgb, clamped);
}
#else
#define SPANFX_SPAN512 0
#endif

#endif
