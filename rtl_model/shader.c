/* shader.c: per-pixel shader (contract in shader.h). */
#include "shader.h"

#include "shade256.h"

void spanfx_shader_init(spanfx_shader_unit *u, const spanfx_design *d, int n_lights, const int64_t *light,
                        const int64_t *half, int channels)
{
    u->channels = channels;
    u->fu = d->unit_frac_bits;
    u->pf = d->power_frac_bits;
    u->cf = d->color_frac_bits;
    u->fo = d->shade_frac_bits;
    u->phong = d->shade_model == 1;
    u->rnd = (fx_round)d->shade_round;
    u->n_lights = n_lights;
    for (int k = 0; k < n_lights; k++)
        for (int i = 0; i < 3; i++) {
            u->L[k][i] = light[k * 3 + i];
            u->H[k][i] = half[k * 3 + i];
        }
    u->kernel = 0;
#if SPANFX_SHADE256
    u->kernel = spanfx_shade256_usable(u);
#endif
}

/* max(0, v) for v with `frac` fraction bits, at pf fraction bits with rounding `rnd` (a
 * constant where the block loops call it), before the saturation at 1. With fewer fraction
 * bits than pf (narrow unit vectors, a wide power input) v is scaled up, exactly. */
FX_ALWAYS_INLINE int64_t positive_part(const spanfx_shader_unit *u, fx_round rnd, int64_t v, int frac)
{
    return v <= 0 ? 0 : frac >= u->pf ? fx_shr(v, frac - u->pf, rnd) : v * (INT64_C(1) << (u->pf - frac));
}

/* The narrowing of a block of dot products to uQ1.pf (max(0, v), saturating at 1) into y;
 * returns the block's largest value before saturation, so that the caller counts the
 * saturated pixels only in a block that has one. */
FX_ALWAYS_INLINE int64_t clamp01_block(const spanfx_shader_unit *u, fx_round rnd, const int64_t *v, int frac, int m,
                                       int32_t *y)
{
    const int64_t one = INT64_C(1) << u->pf;
    int64_t top = 0;
    for (int p = 0; p < m; p++) {
        const int64_t x = positive_part(u, rnd, v[p], frac);
        y[p] = (int32_t)(x > one ? one : x);
        top = x > top ? x : top;
    }
    return top;
}

/* The pixels of a block whose clamp to uQ1.pf saturated, among those with N.L > 0 (`lit`, or
 * all of them without) */
FX_ALWAYS_INLINE uint64_t clamp01_events(const spanfx_shader_unit *u, fx_round rnd, const int64_t *v, int frac, int m,
                                         const int64_t *lit)
{
    const int64_t one = INT64_C(1) << u->pf;
    uint64_t events = 0;
    for (int p = 0; p < m; p++)
        events += (uint64_t)((positive_part(u, rnd, v[p], frac) > one) & (!lit || lit[p] > 0));
    return events;
}

/* c v for every v in [vlo, vhi], added to the interval [*lo, *hi] */
FX_ALWAYS_INLINE void add_term(int64_t c, int64_t vlo, int64_t vhi, int64_t *lo, int64_t *hi)
{
    *lo += c >= 0 ? c * vlo : c * vhi;
    *hi += c >= 0 ? c * vhi : c * vlo;
}

/* Pixels are shaded a block at a time, stage by stage over the block (structure of arrays):
 * the dot products of a light, its clamps, the power unit, then the colour sums, each a loop
 * without a per-pixel branch on the design, that a compiler vectorises (SPANFX_VECTORISED;
 * vectors are sQ1.fu and colours uQ2.cf, at most 18 bits, so every product is 32 x 32 -> 64);
 * the same codes and saturation counts as shading a pixel at a time (tests/c/test_blocks.c,
 * the golden vectors). */
#define SHADE_BLOCK 256

FX_ALWAYS_INLINE void power_block(const spanfx_power_unit *pw, int method, const int32_t *x, int m, int32_t *y)
{
    switch (method) {
    case SPANFX_POW_LUT: {
        const int f = pw->f, k = pw->k;
        const int32_t half = INT32_C(1) << (f - k - 1);
        for (int p = 0; p < m; p++) y[p] = (int32_t)pw->table[(x[p] + half) >> (f - k)];
        break;
    }
    case SPANFX_POW_LUT_LERP: {
        /* as spanfx_power_eval (the table rises, so b >= a); x = 1, the last entry,
         * interpolates toward itself */
        const int sh = pw->f - pw->k;
        const uint32_t last = UINT32_C(1) << pw->k, mask = (UINT32_C(1) << sh) - 1u;
        int32_t i[SHADE_BLOCK], i1[SHADE_BLOCK];
        for (int p = 0; p < m; p++) {
            i[p] = x[p] >> sh;
            i1[p] = (uint32_t)i[p] < last ? i[p] + 1 : i[p];
        }
        for (int p = 0; p < m; p++) {
            const uint32_t a = pw->table[i[p]], b = pw->table[i1[p]];
            /* b - a <= 2^f and frac < 2^(f-k): the product fits 32 bits */
            y[p] = (int32_t)(a + (((b - a) * ((uint32_t)x[p] & mask)) >> sh));
        }
        break;
    }
    default:
        for (int p = 0; p < m; p++) y[p] = (int32_t)spanfx_power_eval(pw, x[p]);
        break;
    }
}

/* N'.V for V a frame constant or per-pixel vectors (V[0] non-null), exact. */
FX_ALWAYS_INLINE void dot_block(const int32_t *nx, const int32_t *ny, const int32_t *nz, const int32_t *const V[3],
                                const int64_t c[3], int m, int64_t *out)
{
    if (V[0]) {
        const int32_t *vx = V[0], *vy = V[1], *vz = V[2];
        for (int p = 0; p < m; p++)
            out[p] = (int64_t)nx[p] * vx[p] + (int64_t)ny[p] * vy[p] + (int64_t)nz[p] * vz[p];
    } else {
        const int32_t cx = (int32_t)c[0], cy = (int32_t)c[1], cz = (int32_t)c[2];
        for (int p = 0; p < m; p++) out[p] = (int64_t)nx[p] * cx + (int64_t)ny[p] * cy + (int64_t)nz[p] * cz;
    }
}

FX_ALWAYS_INLINE void shade_block(const spanfx_shader_unit *u, fx_round rnd, const spanfx_power_unit *pw,
                                  const spanfx_material_regs *mat, const int32_t *const nrm[3],
                                  const spanfx_light_vectors *lights, int64_t p0, int m, int64_t *const out[3],
                                  uint64_t *sat)
{
    const int fu = u->fu, nch = u->channels;
    const int64_t one = INT64_C(1) << u->pf;
    const int32_t *nx = nrm[0] + p0, *ny = nrm[1] + p0, *nz = nrm[2] + p0;
    int64_t acc[3][SHADE_BLOCK], nl[SHADE_BLOCK], dot[SHADE_BLOCK];
    int32_t d[SHADE_BLOCK], x[SHADE_BLOCK], y[SHADE_BLOCK];
    uint64_t events = 0;
    /* bounds of each channel's sum over the block, from the terms' bounds: the colour's
     * narrowing is counted value by value only where they do not fit (fx_narrow_events) */
    int64_t lo[3], hi[3];
    for (int ch = 0; ch < nch; ch++) {
        const int64_t a = mat->ambient[ch] * (INT64_C(1) << u->pf);
        for (int p = 0; p < m; p++) acc[ch][p] = a;
        lo[ch] = hi[ch] = a;
    }
    for (int k = 0; k < u->n_lights; k++) {
        const int interp = lights && lights->lv[k][0];
        const int32_t *const L[3] = {interp ? lights->lv[k][0] + p0 : NULL, interp ? lights->lv[k][1] + p0 : NULL,
                                     interp ? lights->lv[k][2] + p0 : NULL};
        dot_block(nx, ny, nz, L, u->L[k], m, nl);
        /* saturation at 1 is rare (unit vectors a little long): each clamp notes its block's
         * largest value and the block is counted pixel by pixel only when that saturated */
        const int64_t dtop = clamp01_block(u, rnd, nl, 2 * fu, m, d), dmax = dtop < one ? dtop : one;
        if (dtop > one) SPANFX_COUNT(events, clamp01_events(u, rnd, nl, 2 * fu, m, NULL));
        int32_t ymin = 0, ymax = 0; /* the range of the block's specular factors, and 0 */
        if (mat->has_specular) {
            /* the light's specular term counts only where it lights the pixel (N.L > 0) */
            if (u->phong) {
                const int64_t one3 = INT64_C(1) << (2 * fu);
                if (interp)
                    for (int p = 0; p < m; p++) dot[p] = 2 * nl[p] * nz[p] - L[2][p] * one3;
                else
                    for (int p = 0; p < m; p++) dot[p] = 2 * nl[p] * nz[p] - u->L[k][2] * one3;
            } else {
                const int32_t *const H[3] = {interp ? lights->hv[k][0] + p0 : NULL,
                                             interp ? lights->hv[k][1] + p0 : NULL,
                                             interp ? lights->hv[k][2] + p0 : NULL};
                dot_block(nx, ny, nz, H, u->H[k], m, dot);
            }
            const int frac = u->phong ? 3 * fu : 2 * fu;
            if (clamp01_block(u, rnd, dot, frac, m, x) > one)
                SPANFX_COUNT(events, clamp01_events(u, rnd, dot, frac, m, nl));
            power_block(pw, pw->method, x, m, y);
            for (int p = 0; p < m; p++) {
                y[p] = nl[p] > 0 ? y[p] : 0;
                ymin = y[p] < ymin ? y[p] : ymin;
                ymax = y[p] > ymax ? y[p] : ymax;
            }
        }
        for (int ch = 0; ch < nch; ch++) {
            const int32_t dc = (int32_t)mat->diffuse[k][ch], sc = (int32_t)mat->specular[k][ch];
            add_term(dc, 0, dmax, &lo[ch], &hi[ch]);
            if (mat->has_specular) add_term(sc, ymin, ymax, &lo[ch], &hi[ch]);
            int64_t *a = acc[ch];
            if (mat->has_specular)
                for (int p = 0; p < m; p++) a[p] += (int64_t)dc * d[p] + (int64_t)sc * y[p];
            else
                for (int p = 0; p < m; p++) a[p] += (int64_t)dc * d[p];
        }
    }
    /* the sum to sQ2.fo */
    const fx_fmt ofmt = fx_sq(2, u->fo);
    const int shift = u->cf + u->pf - u->fo;
    for (int ch = 0; ch < nch; ch++) {
        for (int p = 0; p < m; p++) out[ch][p0 + p] = fx_narrow(acc[ch][p], shift, ofmt, rnd, FX_SAT, NULL);
        SPANFX_COUNT(events, fx_narrow_events(acc[ch], m, lo[ch], hi[ch], shift, ofmt, rnd, FX_SAT));
    }
    SPANFX_COUNT(*sat, events);
}

FX_ALWAYS_INLINE void shade_all(const spanfx_shader_unit *u, fx_round rnd, const spanfx_power_unit *pw,
                                const spanfx_material_regs *m, const int32_t *const nrm[3],
                                const spanfx_light_vectors *lights, int64_t n, int64_t *const out[3], uint64_t *sat)
{
    for (int64_t p0 = 0; p0 < n; p0 += SHADE_BLOCK)
        shade_block(u, rnd, pw, m, nrm, lights, p0, (int)(n - p0 < SHADE_BLOCK ? n - p0 : SHADE_BLOCK), out, sat);
}

SPANFX_VECTORISED void spanfx_shader_run(const spanfx_shader_unit *u, const spanfx_power_unit *pw,
                                         const spanfx_material_regs *m, const int32_t *const nrm[3],
                                         const spanfx_light_vectors *lights, int64_t n, int64_t *const out[3],
                                         spanfx_counters *c)
{
    uint64_t *sat = &c->sat[SPANFX_UNIT_SHADER];
#if SPANFX_SHADE256
    if (u->kernel && shade256_fits(u, pw, m, lights)) {
        shade256_run(u, u->rnd, pw, m, nrm, n, out, sat);
        return;
    }
#endif
    switch (u->rnd) {
    case FX_TRUNC: shade_all(u, FX_TRUNC, pw, m, nrm, lights, n, out, sat); break;
    case FX_HALF_UP: shade_all(u, FX_HALF_UP, pw, m, nrm, lights, n, out, sat); break;
    default: shade_all(u, FX_HALF_EVEN, pw, m, nrm, lights, n, out, sat); break;
    }
}

void spanfx_shade_codes(const spanfx_shader_unit *u, const spanfx_power_unit *pw, const spanfx_material_regs *m,
                        const int32_t *const nrm[3], const spanfx_light_vectors *lights, int64_t n,
                        const spanfx_quant_unit *q, uint16_t *rgb, spanfx_counters *c)
{
#if SPANFX_SHADE256
    if (u->kernel && shade256_fits(u, pw, m, lights) && shade256_quant_fits(u, q)) {
        shade256_codes_run(u, u->rnd, pw, m, nrm, n, q, rgb, &c->sat[SPANFX_UNIT_SHADER], &c->sat[SPANFX_UNIT_OUTPUT]);
        return;
    }
#endif
    int64_t col[3][SHADE_BLOCK];
    int64_t *const c3[3] = {col[0], col[1], col[2]};
    const int64_t *const cq[3] = {col[0], col[1], col[2]};
    spanfx_light_vectors lv;
    for (int64_t p0 = 0; p0 < n; p0 += SHADE_BLOCK) {
        const int64_t b = n - p0 < SHADE_BLOCK ? n - p0 : SHADE_BLOCK;
        const int32_t *const n3[3] = {nrm[0] + p0, nrm[1] + p0, nrm[2] + p0};
        if (lights)
            for (int k = 0; k < SPANFX_MAX_LIGHTS; k++)
                for (int i = 0; i < 3; i++) {
                    lv.lv[k][i] = lights->lv[k][i] ? lights->lv[k][i] + p0 : NULL;
                    lv.hv[k][i] = lights->hv[k][i] ? lights->hv[k][i] + p0 : NULL;
                }
        spanfx_shader_run(u, pw, m, n3, lights ? &lv : NULL, b, c3, c);
        spanfx_quant_rgb(q, cq, u->channels, b, rgb + 3 * p0, &c->sat[SPANFX_UNIT_OUTPUT]);
    }
}
