/* The fit row loop's span (engine.c, fit_rows_loop) eight fragments at a time with AVX2, on
 * processors that have it and not AVX-512 (span512.h), picked when the frame starts
 * (spanfx_span256_usable).
 *
 * The contract is span512.h's, which is the scalar loop's: fragment k of the span has
 * z = zv + k gz and colour sums t_c = t_c + k G_c (modulo 2^64, exact where rows_fit admitted
 * the rows), its z code the round-half-even narrowing of z by `shift` bits (shift >= 1), its
 * colour codes t_c >> f, or with `clamp` floor(t_c / 2^f) clamped to [0, max] and each clamped
 * value of a colour channel counted; it passes the depth test of compare `func` against zb[k],
 * and a passing fragment writes its z code, prim and three colour codes.
 *
 * AVX2 has no 64-bit arithmetic shift and no 16-bit masked store, so the narrowings shift an
 * offset value logically (exact over the ranges rows_fit admits: z codes 0 to 2^24, |t| < 2^62),
 * z codes (24 bits) are compared and stored as 32-bit lanes, and a group of eight fragments
 * that all pass stores its z codes, ids and interleaved colours whole. Any other group (a depth
 * failure, the span's last fragments) blends its passing fragments into the eight pixels'
 * z codes, ids and colours as read, and stores them whole: AVX2's masked stores are slow on
 * some processors. The pixels past the span are the band's own (a thread draws whole rows), so
 * rewriting them unchanged is safe; a group that would reach past the row's end (`room`, the
 * pixels from the span's first to the row's end) writes its passing fragments one by one.
 * Integer operations only: the same frame as the scalar loop (tests/test_fast_rows.py draws
 * with each; tests/c/test_span_kernels.c holds the kernel to this contract fragment by
 * fragment). */
#ifndef SPANFX_SPAN256_H
#define SPANFX_SPAN256_H

#include "span512.h"

#if SPANFX_SPAN512
#define SPANFX_SPAN256 1
#include <string.h>

#define SPAN256_TARGET __attribute__((target("avx2,popcnt")))

/* SPANFX_SPAN256=0 in the environment keeps the scalar loop where AVX-512 is absent or
 * SPANFX_SPAN512=0 has put it aside: the tests draw with each */
static inline int spanfx_span256_usable(void)
{
    return spanfx_kernel_allowed("SPANFX_SPAN256") && spanfx_cpu_avx2();
}

/* floor(t / 2^f) clamped to [0, max] for |t| < 2^62, the lanes clamped set in *out */
SPAN256_TARGET __attribute__((always_inline)) static inline __m256i
span256_clamp(__m256i t, __m128i fs, __m256i bias, __m256i sub, __m256i vmax, __m256i *out)
{
    const __m256i r = _mm256_sub_epi64(_mm256_srl_epi64(_mm256_add_epi64(t, bias), fs), sub);
    const __m256i lo = _mm256_cmpgt_epi64(_mm256_setzero_si256(), r), hi = _mm256_cmpgt_epi64(r, vmax);
    *out = _mm256_or_si256(lo, hi);
    return _mm256_blendv_epi8(_mm256_andnot_si256(lo, r), vmax, hi);
}

SPAN256_TARGET __attribute__((always_inline)) static inline uint64_t
span256_loop(int func, int clamp, int nc, int64_t n, int64_t room, int64_t zv, const span512_steps *st, int shift,
             const uint64_t *t, int f, int64_t max, int32_t *zb, int32_t *ids, int32_t prim, uint16_t *rgb,
             uint64_t *clamped)
{
    __m256i Z[2], T[3][2], G8[3];
    const __m256i Z8 = _mm256_set1_epi64x((int64_t)st->eight[0]);
    for (int h = 0; h < 2; h++) {
        Z[h] = _mm256_add_epi64(_mm256_set1_epi64x(zv), _mm256_loadu_si256((const __m256i *)(st->lane[0] + 4 * h)));
        for (int c = 0; c < 3; c++)
            T[c][h] = _mm256_add_epi64(_mm256_set1_epi64x((int64_t)t[c]),
                                       _mm256_loadu_si256((const __m256i *)(st->lane[c + 1] + 4 * h)));
    }
    for (int c = 0; c < 3; c++) G8[c] = _mm256_set1_epi64x((int64_t)st->eight[c + 1]);
    const __m128i zs = _mm_cvtsi32_si128(shift), fs = _mm_cvtsi32_si128(f);
    /* round half even of z >= -2^(shift-1): floor((z + 2^shift + 2^(shift-1) - 1 + bit shift of z)
     * / 2^shift) - 1, the sum never negative */
    const __m256i one = _mm256_set1_epi64x(1),
                  zbias = _mm256_set1_epi64x((int64_t)((UINT64_C(3) << (shift - 1)) - 1));
    /* floor(t / 2^f) = floor((t + 2^62) / 2^f) - 2^(62-f) */
    const __m256i tbias = _mm256_set1_epi64x(INT64_C(1) << 62), tsub = _mm256_set1_epi64x(INT64_C(1) << (62 - f));
    const __m256i vmax = _mm256_set1_epi64x(max), pid = _mm256_set1_epi32(prim);
    const __m256i lo32 = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7), iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    /* a pixel's 64-bit lane r | g << 16 | b << 32 to its six bytes, two pixels a 128-bit lane */
    const __m256i pack6 = _mm256_setr_epi8(0, 1, 2, 3, 4, 5, 8, 9, 10, 11, 12, 13, -1, -1, -1, -1, 0, 1, 2, 3, 4, 5,
                                           8, 9, 10, 11, 12, 13, -1, -1, -1, -1);
    /* word w of the group's 24 colour words belongs to pixel w / 3: its bit of the pass mask */
    const __m128i wbit[3] = {_mm_setr_epi16(1, 1, 1, 2, 2, 2, 4, 4), _mm_setr_epi16(4, 8, 8, 8, 16, 16, 16, 32),
                             _mm_setr_epi16(32, 32, 64, 64, 64, 128, 128, 128)};
    uint64_t passed = 0, nclamped = 0;
    for (int64_t k = 0; k < n; k += 8) {
        const int full = n - k >= 8;
        const __m256i live = full ? _mm256_set1_epi32(-1) : _mm256_cmpgt_epi32(_mm256_set1_epi32((int)(n - k)), iota);
        __m256i zc64[2];
        for (int h = 0; h < 2; h++) {
            const __m256i odd = _mm256_and_si256(_mm256_srl_epi64(Z[h], zs), one);
            zc64[h] = _mm256_sub_epi64(_mm256_srl_epi64(_mm256_add_epi64(_mm256_add_epi64(Z[h], zbias), odd), zs), one);
        }
        const __m256i zc = _mm256_permute2x128_si256(_mm256_permutevar8x32_epi32(zc64[0], lo32),
                                                     _mm256_permutevar8x32_epi32(zc64[1], lo32), 0x20);
        const __m256i old = full ? _mm256_loadu_si256((const __m256i *)(zb + k)) : _mm256_maskload_epi32(zb + k, live);
        const __m256i p = func == 0   ? _mm256_and_si256(live, _mm256_cmpgt_epi32(old, zc))
                          : func == 1 ? _mm256_andnot_si256(_mm256_cmpgt_epi32(zc, old), live)
                          : func == 2 ? _mm256_and_si256(live, _mm256_cmpgt_epi32(zc, old))
                          : func == 3 ? _mm256_andnot_si256(_mm256_cmpgt_epi32(old, zc), live)
                                      : live;
        const unsigned m = (unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(p));
        __m256i px[2];
        for (int h = 0; h < 2; h++) {
            __m256i code[3];
            for (int c = 0; c < 3; c++) {
                if (!clamp) {
                    code[c] = _mm256_srl_epi64(T[c][h], fs);
                    continue;
                }
                __m256i out;
                code[c] = span256_clamp(T[c][h], fs, tbias, tsub, vmax, &out);
                if (c < nc) {
                    const unsigned lanes = (unsigned)_mm256_movemask_pd(_mm256_castsi256_pd(out));
                    const unsigned inside = full ? 0xFu : (unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(live)) >> (4 * h);
                    nclamped += (uint64_t)__builtin_popcount(lanes & inside & 0xFu);
                }
            }
            px[h] = _mm256_or_si256(_mm256_or_si256(code[0], _mm256_slli_epi64(code[1], 16)),
                                    _mm256_slli_epi64(code[2], 32));
        }
        if (m == 0xFFu || (m && k + 8 <= room)) {
            const __m256i s0 = _mm256_shuffle_epi8(px[0], pack6), s1 = _mm256_shuffle_epi8(px[1], pack6);
            const __m128i c0 = _mm256_castsi256_si128(s0), c1 = _mm256_extracti128_si256(s0, 1),
                          c2 = _mm256_castsi256_si128(s1), c3 = _mm256_extracti128_si256(s1, 1);
            __m128i w[3] = {_mm_or_si128(c0, _mm_slli_si128(c1, 12)),
                            _mm_or_si128(_mm_srli_si128(c1, 4), _mm_slli_si128(c2, 8)),
                            _mm_or_si128(_mm_srli_si128(c2, 8), _mm_slli_si128(c3, 4))};
            __m256i zw = zc, iw = pid;
            __m128i *dst = (__m128i *)(rgb + 3 * k);
            if (m != 0xFFu) {
                const __m128i mw = _mm_set1_epi16((short)m);
                for (int i = 0; i < 3; i++)
                    w[i] = _mm_blendv_epi8(_mm_loadu_si128(dst + i), w[i],
                                           _mm_cmpeq_epi16(_mm_and_si128(mw, wbit[i]), wbit[i]));
                zw = _mm256_blendv_epi8(full ? old : _mm256_loadu_si256((const __m256i *)(zb + k)), zc, p);
                iw = _mm256_blendv_epi8(_mm256_loadu_si256((const __m256i *)(ids + k)), pid, p);
            }
            _mm256_storeu_si256((__m256i *)(zb + k), zw);
            _mm256_storeu_si256((__m256i *)(ids + k), iw);
            for (int i = 0; i < 3; i++) _mm_storeu_si128(dst + i, w[i]);
        } else if (m) {
            int32_t z32[8];
            uint64_t codes[8];
            _mm256_storeu_si256((__m256i *)z32, zc);
            _mm256_storeu_si256((__m256i *)codes, px[0]);
            _mm256_storeu_si256((__m256i *)(codes + 4), px[1]);
            for (unsigned b = m; b; b &= b - 1) {
                const int i = __builtin_ctz(b);
                uint16_t w[4];
                memcpy(w, codes + i, sizeof w);
                memcpy(rgb + 3 * (k + i), w, 3 * sizeof(uint16_t));
                zb[k + i] = z32[i];
                ids[k + i] = prim;
            }
        }
        passed += (uint64_t)__builtin_popcount(m);
        for (int h = 0; h < 2; h++) {
            Z[h] = _mm256_add_epi64(Z[h], Z8);
            for (int c = 0; c < 3; c++) T[c][h] = _mm256_add_epi64(T[c][h], G8[c]);
        }
    }
    if (clamp) *clamped += nclamped;
    return passed;
}

/* not always_inline: the row loop's versions for other processors keep a call they never make */
SPAN256_TARGET static inline uint64_t
spanfx_span256(int func, int clamp, int nc, int64_t n, int64_t room, int64_t zv, const span512_steps *st, int shift,
               const uint64_t *t, int f, int64_t max, int32_t *zb, int32_t *ids, int32_t prim, uint16_t *rgb,
               uint64_t *clamped)
{
    return span256_loop(func, clamp, nc, n, room, zv, st, shift, t, f, max, zb, ids, prim, rgb, clamped);
}
#else
#define SPANFX_SPAN256 0
#endif

#endif
