/* depth.c: the depth unit (contract in depth.h). */
#include "depth.h"

#include <stdlib.h>

#include "depth256.h"
#include "fixed.h"

void spanfx_depth_on(spanfx_depth_unit *u, const spanfx_design *d, int32_t *zbuf)
{
    u->zbuf = zbuf;
    u->width = d->width;
    u->row0 = 0;
    u->bits = spanfx_depth_bits(d);
    u->func = d->depth_func;
    u->kernel = 0;
#if SPANFX_DEPTH256
    u->kernel = spanfx_depth256_usable();
#endif
}

int spanfx_depth_alloc(spanfx_depth_unit *u, const spanfx_design *d, int64_t rows)
{
    spanfx_depth_on(u, d, malloc((size_t)((int64_t)d->width * rows) * sizeof *u->zbuf));
    return u->zbuf ? 0 : -1;
}

void spanfx_depth_clear(const spanfx_depth_unit *u, int64_t j0, int64_t j1)
{
    spanfx_depth_clear_cols(u, j0, j1, 0, u->width);
}

void spanfx_depth_clear_cols(const spanfx_depth_unit *u, int64_t j0, int64_t j1, int64_t i0, int64_t i1)
{
    const int32_t clear = u->func == 2 || u->func == 3 ? -1 : INT32_C(1) << u->bits;
    for (int64_t j = j0; j < j1; j++) {
        int32_t *z = u->zbuf + (j - u->row0) * u->width;
        for (int64_t i = i0; i < i1; i++) z[i] = clear;
    }
}

int spanfx_depth_init(spanfx_depth_unit *u, const spanfx_design *d)
{
    if (spanfx_depth_alloc(u, d, d->height) != 0) return -1;
    spanfx_depth_clear(u, 0, d->height);
    return 0;
}

void spanfx_depth_free(spanfx_depth_unit *u)
{
    free(u->zbuf);
    u->zbuf = NULL;
}

/* The loop of one compare function; each caller below passes a constant. */
FX_ALWAYS_INLINE int64_t depth_loop(const spanfx_depth_unit *u, int func, const int64_t *z, int reg_frac, int64_t m,
                                    int32_t *zb, int64_t *zc, int64_t *old, uint8_t *pass, uint64_t *sat)
{
    const fx_fmt zf = fx_uq(0, u->bits);
    const int shift = reg_frac - u->bits;
    int64_t passed = 0;
    for (int64_t k = 0; k < m; k++) {
        const int64_t c = fx_narrow(z[k], shift, zf, FX_HALF_EVEN, FX_SAT, sat), o = zb[k];
        const int p = spanfx_depth_pass(func, c, o);
        zc[k] = c;
        old[k] = o;
        pass[k] = (uint8_t)p;
        zb[k] = p ? (int32_t)c : zb[k];
        passed += p;
    }
    return passed;
}

int64_t spanfx_depth_run(const spanfx_depth_unit *u, const int64_t *z, int reg_frac, int64_t m, int64_t j, int64_t i0,
                         int64_t *zc, int64_t *old, uint8_t *pass, uint64_t *sat)
{
    int32_t *zb = u->zbuf + (j - u->row0) * u->width + i0;
    switch (u->func) {
    case 0: return depth_loop(u, 0, z, reg_frac, m, zb, zc, old, pass, sat);
    case 1: return depth_loop(u, 1, z, reg_frac, m, zb, zc, old, pass, sat);
    case 2: return depth_loop(u, 2, z, reg_frac, m, zb, zc, old, pass, sat);
    case 3: return depth_loop(u, 3, z, reg_frac, m, zb, zc, old, pass, sat);
    default: return depth_loop(u, 4, z, reg_frac, m, zb, zc, old, pass, sat);
    }
}

/* The fused loop of one compare function. z is rounded and clamped without counting; only a
 * run whose codes reach 0 or the largest code (what a clamp gives) is counted value by value,
 * so the count is that of one per value. */
FX_ALWAYS_INLINE int64_t depth_write_loop(const spanfx_depth_unit *u, int func, const int64_t *z, int reg_frac,
                                          int64_t m, int32_t *zb, const uint16_t *codes, int32_t prim, uint16_t *rgb,
                                          int32_t *ids, uint64_t *sat)
{
    const fx_fmt zf = fx_uq(0, u->bits);
    const int shift = reg_frac - u->bits;
    int64_t passed = 0, cmin = INT64_MAX, cmax = -1;
    for (int64_t k = 0; k < m; k++) {
        const int64_t c = fx_narrow(z[k], shift, zf, FX_HALF_EVEN, FX_SAT, NULL), o = zb[k];
        const int p = spanfx_depth_pass(func, c, o);
        cmin = c < cmin ? c : cmin;
        cmax = c > cmax ? c : cmax;
        if (p) {
            zb[k] = (int32_t)c;
            ids[k] = prim;
            rgb[3 * k] = codes[3 * k];
            rgb[3 * k + 1] = codes[3 * k + 1];
            rgb[3 * k + 2] = codes[3 * k + 2];
        }
        passed += p;
    }
    if (m > 0 && (cmin == 0 || cmax == fx_max(zf))) {
        uint64_t events = 0;
        for (int64_t k = 0; k < m; k++) (void)fx_narrow(z[k], shift, zf, FX_HALF_EVEN, FX_SAT, &events);
        *sat += events;
    }
    return passed;
}

int64_t spanfx_depth_write(const spanfx_depth_unit *u, const int64_t *z, int reg_frac, int64_t m, int64_t j,
                           int64_t i0, const uint16_t *codes, int32_t prim, uint16_t *rgb, int32_t *ids,
                           uint64_t *sat)
{
    int32_t *zb = u->zbuf + (j - u->row0) * u->width + i0;
    switch (u->func) {
    case 0: return depth_write_loop(u, 0, z, reg_frac, m, zb, codes, prim, rgb, ids, sat);
    case 1: return depth_write_loop(u, 1, z, reg_frac, m, zb, codes, prim, rgb, ids, sat);
    case 2: return depth_write_loop(u, 2, z, reg_frac, m, zb, codes, prim, rgb, ids, sat);
    case 3: return depth_write_loop(u, 3, z, reg_frac, m, zb, codes, prim, rgb, ids, sat);
    default: return depth_write_loop(u, 4, z, reg_frac, m, zb, codes, prim, rgb, ids, sat);
    }
}

/* The runs of a block for one compare function: the block's z codes first, rounded and clamped
 * without counting in one loop over the block, their extremes with them (a block whose codes
 * reach 0 or the largest code is counted value by value, as spanfx_depth_write counts each run);
 * then the runs' tests and writes. */
FX_ALWAYS_INLINE int64_t depth_segs_loop(const spanfx_depth_unit *u, int func, const int32_t *zc,
                                         const spanfx_depth_seg *seg, int nseg, const uint16_t *codes, uint16_t *rgb,
                                         int32_t *ids, int64_t W)
{
    int64_t passed = 0, off = 0;
    for (int s = 0; s < nseg; s++) {
        const int64_t j = seg[s].j, i0 = seg[s].i0, m = seg[s].m;
        const int32_t prim = seg[s].prim;
        int32_t *zb = u->zbuf + (j - u->row0) * u->width + i0, *id = ids + (j - u->row0) * W + i0;
        uint16_t *px = rgb + ((j - u->row0) * W + i0) * 3;
        const int32_t *zs = zc + off;
        const uint16_t *cs = codes + off * 3;
        for (int64_t k = 0; k < m; k++) {
            const int32_t c = zs[k];
            const int p = spanfx_depth_pass(func, c, zb[k]);
            if (p) {
                zb[k] = c;
                id[k] = prim;
                px[3 * k] = cs[3 * k];
                px[3 * k + 1] = cs[3 * k + 1];
                px[3 * k + 2] = cs[3 * k + 2];
            }
            passed += p;
        }
        off += m;
    }
    return passed;
}

SPANFX_VECTORISED int64_t spanfx_depth_write_segs(const spanfx_depth_unit *u, const int64_t *z, int reg_frac,
                                                  const spanfx_depth_seg *seg, int nseg, const uint16_t *codes,
                                                  uint16_t *rgb, int32_t *ids, int64_t W, uint64_t *sat)
{
    enum { MAXN = 4096 };
    int32_t zc[MAXN];
    int64_t n = 0;
    for (int s = 0; s < nseg; s++) n += seg[s].m;
    if (n > MAXN) {
        /* more than a block: run by run */
        int64_t passed = 0, off = 0;
        for (int s = 0; s < nseg; s++) {
            const int64_t at = (seg[s].j - u->row0) * W + seg[s].i0;
            passed += spanfx_depth_write(u, z + off, reg_frac, seg[s].m, seg[s].j, seg[s].i0, codes + off * 3,
                                         seg[s].prim, rgb + at * 3, ids + at, sat);
            off += seg[s].m;
        }
        return passed;
    }
    const fx_fmt zf = fx_uq(0, u->bits);
    const int shift = reg_frac - u->bits;
    int64_t cmin = INT64_MAX, cmax = -1;
    for (int64_t k = 0; k < n; k++) {
        const int64_t c = fx_narrow(z[k], shift, zf, FX_HALF_EVEN, FX_SAT, NULL);
        zc[k] = (int32_t)c;
        cmin = c < cmin ? c : cmin;
        cmax = c > cmax ? c : cmax;
    }
    if (n > 0 && (cmin == 0 || cmax == fx_max(zf))) {
        uint64_t events = 0;
        for (int64_t k = 0; k < n; k++) (void)fx_narrow(z[k], shift, zf, FX_HALF_EVEN, FX_SAT, &events);
        *sat += events;
    }
#if SPANFX_DEPTH256
    if (u->kernel) return spanfx_depth256(u, zc, n, seg, nseg, codes, rgb, ids, W);
#endif
    switch (u->func) {
    case 0: return depth_segs_loop(u, 0, zc, seg, nseg, codes, rgb, ids, W);
    case 1: return depth_segs_loop(u, 1, zc, seg, nseg, codes, rgb, ids, W);
    case 2: return depth_segs_loop(u, 2, zc, seg, nseg, codes, rgb, ids, W);
    case 3: return depth_segs_loop(u, 3, zc, seg, nseg, codes, rgb, ids, W);
    default: return depth_segs_loop(u, 4, zc, seg, nseg, codes, rgb, ids, W);
    }
}
