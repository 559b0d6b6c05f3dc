/* The depth unit's test and writes of a block's runs (depth.c, depth_segs_loop) eight fragments
 * at a time with AVX2. Picked when the unit is allocated (spanfx_depth_alloc sets u->kernel);
 * SPANFX_DEPTH256=0 in the environment keeps the fragment loop.
 *
 * The contract is the loop's: fragment k of a run passes the compare `func` of its code zc[k]
 * against the buffer's, and a passing fragment writes its code, its run's prim and its three
 * colour codes; runs in order, fragments in order (the fragments of a run are distinct pixels,
 * so eight at once are the eight in turn). A group of eight that all pass stores whole; any
 * other group blends its passing fragments into the eight pixels' codes, ids and colours as read
 * and stores them whole, where the row has room for eight (the pixels past the run are the
 * frame's or the band's own and are rewritten unchanged), else writes its passing fragments one
 * by one. Codes past a run are read with masked loads, or from a copy, never past the caller's
 * arrays. Integer operations only: the same buffer, frame and count as the loop
 * (tests/c/test_depth.c compares the block writes with the fragment-at-a-time writes, with the
 * kernel and without, over blocks of runs of several primitives). */
#ifndef SPANFX_DEPTH256_H
#define SPANFX_DEPTH256_H

#include <stdint.h>
#include <string.h>

#include "depth.h"
#include "kernels.h"

#if SPANFX_KERNELS
#define SPANFX_DEPTH256 1

#define DEPTH256_TARGET __attribute__((target("avx2,popcnt")))

static inline int spanfx_depth256_usable(void)
{
    return spanfx_kernel_allowed("SPANFX_DEPTH256") && spanfx_cpu_avx2();
}

/* The runs of a block: zc their n codes (run after run), codes their 3 n colour codes */
DEPTH256_TARGET __attribute__((always_inline)) static inline int64_t
depth256_loop(const spanfx_depth_unit *u, int func, const int32_t *zc, int64_t n, const spanfx_depth_seg *seg,
              int nseg, const uint16_t *codes, uint16_t *rgb, int32_t *ids, int64_t W)
{
    const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    /* word w of a group's 24 colour words belongs to fragment w / 3: its bit of the pass mask */
    const __m128i wbit[3] = {_mm_setr_epi16(1, 1, 1, 2, 2, 2, 4, 4), _mm_setr_epi16(4, 8, 8, 8, 16, 16, 16, 32),
                             _mm_setr_epi16(32, 32, 64, 64, 64, 128, 128, 128)};
    const int64_t rowlen = W < u->width ? W : u->width;
    int64_t passed = 0, off = 0;
    for (int s = 0; s < nseg; s++) {
        const int64_t j = seg[s].j, i0 = seg[s].i0, m = seg[s].m, room = rowlen - i0;
        const int32_t prim = seg[s].prim;
        const __m256i pid = _mm256_set1_epi32(prim);
        int32_t *zb = u->zbuf + (j - u->row0) * u->width + i0, *id = ids + (j - u->row0) * W + i0;
        uint16_t *px = rgb + ((j - u->row0) * W + i0) * 3;
        const int32_t *zs = zc + off;
        const uint16_t *cs = codes + off * 3;
        for (int64_t k = 0; k < m; k += 8) {
            const int full = m - k >= 8;
            const __m256i live = full ? _mm256_set1_epi32(-1) : _mm256_cmpgt_epi32(_mm256_set1_epi32((int)(m - k)), iota);
            const __m256i c = full ? _mm256_loadu_si256((const __m256i *)(zs + k)) : _mm256_maskload_epi32(zs + k, live);
            const int wide = full || k + 8 <= room;
            const __m256i old = wide ? _mm256_loadu_si256((const __m256i *)(zb + k)) : _mm256_maskload_epi32(zb + k, live);
            const __m256i p = func == 0   ? _mm256_and_si256(live, _mm256_cmpgt_epi32(old, c))
                              : func == 1 ? _mm256_andnot_si256(_mm256_cmpgt_epi32(c, old), live)
                              : func == 2 ? _mm256_and_si256(live, _mm256_cmpgt_epi32(c, old))
                              : func == 3 ? _mm256_andnot_si256(_mm256_cmpgt_epi32(old, c), live)
                                          : live;
            const unsigned pm = (unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(p));
            passed += __builtin_popcount(pm);
            if (!pm) continue;
            if (wide) {
                /* the group's 24 colour words: the run's own, then (a short group) any words */
                uint16_t tmp[24];
                const uint16_t *src = cs + 3 * k;
                if (off + k + 8 > n) {
                    memset(tmp, 0, sizeof tmp);
                    memcpy(tmp, src, (size_t)(3 * (m - k)) * sizeof *tmp);
                    src = tmp;
                }
                __m128i *dst = (__m128i *)(px + 3 * k);
                __m128i w[3];
                for (int i = 0; i < 3; i++) w[i] = _mm_loadu_si128((const __m128i *)src + i);
                __m256i zw = c, iw = pid;
                if (pm != 0xFFu) {
                    const __m128i mw = _mm_set1_epi16((short)pm);
                    for (int i = 0; i < 3; i++)
                        w[i] = _mm_blendv_epi8(_mm_loadu_si128(dst + i), w[i],
                                               _mm_cmpeq_epi16(_mm_and_si128(mw, wbit[i]), wbit[i]));
                    zw = _mm256_blendv_epi8(old, c, p);
                    iw = _mm256_blendv_epi8(_mm256_loadu_si256((const __m256i *)(id + k)), pid, p);
                }
                _mm256_storeu_si256((__m256i *)(zb + k), zw);
                _mm256_storeu_si256((__m256i *)(id + k), iw);
                for (int i = 0; i < 3; i++) _mm_storeu_si128(dst + i, w[i]);
            } else {
                for (unsigned b = pm; b; b &= b - 1) {
                    const int64_t i = k + __builtin_ctz(b);
                    zb[i] = zs[i];
                    id[i] = prim;
                    memcpy(px + 3 * i, cs + 3 * i, 3 * sizeof *px);
                }
            }
        }
        off += m;
    }
    return passed;
}

/* not always_inline: depth_write_segs's versions for other processors keep a call they never make */
DEPTH256_TARGET static inline int64_t spanfx_depth256(const spanfx_depth_unit *u, const int32_t *zc, int64_t n,
                                                      const spanfx_depth_seg *seg, int nseg, const uint16_t *codes,
                                                      uint16_t *rgb, int32_t *ids, int64_t W)
{
    switch (u->func) {
    case 0: return depth256_loop(u, 0, zc, n, seg, nseg, codes, rgb, ids, W);
    case 1: return depth256_loop(u, 1, zc, n, seg, nseg, codes, rgb, ids, W);
    case 2: return depth256_loop(u, 2, zc, n, seg, nseg, codes, rgb, ids, W);
    case 3: return depth256_loop(u, 3, zc, n, seg, nseg, codes, rgb, ids, W);
    default: return depth256_loop(u, 4, zc, n, seg, nseg, codes, rgb, ids, W);
    }
}
#else
#define SPANFX_DEPTH256 0
#endif

#endif
