/* shader.c: per-pixel shader (contract in shader.h). */
#include "shader.h"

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
}

/* max(0, v) for v with `frac` fraction bits, narrowed to uQ1.pf with rounding `rnd` (a
 * constant where the block loops call it), saturating at 1; *over is set when it saturated. */
FX_ALWAYS_INLINE int64_t clamp01(const spanfx_shader_unit *u, fx_round rnd, int64_t v, int frac, int *over)
{
    const int64_t one = INT64_C(1) << u->pf;
    const int64_t x = v <= 0 ? 0 : fx_shr(v, frac - u->pf, rnd);
    *over = x > one;
    return x > one ? one : x;
}

/* Pixels are shaded a block at a time, stage by stage over the block (structure of arrays):
 * the dot products of a light, its clamps, the power unit, then the colour sums, each a loop
 * without a per-pixel branch on the design; the same codes and saturation counts as shading a
 * pixel at a time (tests/c/test_phong.c, the golden vectors). */
#define SHADE_BLOCK 64

FX_ALWAYS_INLINE void power_block(const spanfx_power_unit *pw, int method, const int64_t *x, int64_t m, int64_t *y)
{
    switch (method) {
    case SPANFX_POW_LUT: {
        const int f = pw->f, k = pw->k;
        const int64_t half = INT64_C(1) << (f - k - 1);
        for (int64_t p = 0; p < m; p++) y[p] = pw->table[(x[p] + half) >> (f - k)];
        break;
    }
    default:
        for (int64_t p = 0; p < m; p++) y[p] = spanfx_power_eval(pw, x[p]);
        break;
    }
}

FX_ALWAYS_INLINE void shade_block(const spanfx_shader_unit *u, fx_round rnd, const spanfx_power_unit *pw,
                                  const spanfx_material_regs *mat, const int64_t *const nrm[3],
                                  const spanfx_light_vectors *lights, int64_t p0, int64_t m, int64_t *const out[3],
                                  uint64_t *sat)
{
    const int fu = u->fu, nch = u->channels;
    const int64_t *nx = nrm[0] + p0, *ny = nrm[1] + p0, *nz = nrm[2] + p0;
    int64_t acc[3][SHADE_BLOCK], nl[SHADE_BLOCK], d[SHADE_BLOCK], x[SHADE_BLOCK], y[SHADE_BLOCK];
    uint64_t events = 0;
    for (int ch = 0; ch < nch; ch++) {
        const int64_t a = mat->ambient[ch] * (INT64_C(1) << u->pf);
        for (int64_t p = 0; p < m; p++) acc[ch][p] = a;
    }
    for (int k = 0; k < u->n_lights; k++) {
        const int interp = lights && lights->lv[k][0];
        if (interp) {
            const int64_t *lx = lights->lv[k][0] + p0, *ly = lights->lv[k][1] + p0, *lz = lights->lv[k][2] + p0;
            for (int64_t p = 0; p < m; p++) nl[p] = nx[p] * lx[p] + ny[p] * ly[p] + nz[p] * lz[p];
        } else {
            const int64_t lx = u->L[k][0], ly = u->L[k][1], lz = u->L[k][2];
            for (int64_t p = 0; p < m; p++) nl[p] = nx[p] * lx + ny[p] * ly + nz[p] * lz;
        }
        for (int64_t p = 0; p < m; p++) {
            int over;
            d[p] = clamp01(u, rnd, nl[p], 2 * fu, &over);
            SPANFX_COUNT(events, (uint64_t)over);
        }
        if (mat->has_specular) {
            /* the light's specular term counts only where it lights the pixel (N.L > 0) */
            if (u->phong) {
                const int64_t *lz = interp ? lights->lv[k][2] + p0 : NULL;
                const int64_t one3 = INT64_C(1) << (2 * fu);
                for (int64_t p = 0; p < m; p++) {
                    const int64_t rv = 2 * nl[p] * nz[p] - (lz ? lz[p] : u->L[k][2]) * one3;
                    int over;
                    x[p] = clamp01(u, rnd, rv, 3 * fu, &over);
                    SPANFX_COUNT(events, (uint64_t)(over & (nl[p] > 0)));
                }
            } else if (interp) {
                const int64_t *hx = lights->hv[k][0] + p0, *hy = lights->hv[k][1] + p0, *hz = lights->hv[k][2] + p0;
                for (int64_t p = 0; p < m; p++) {
                    int over;
                    x[p] = clamp01(u, rnd, nx[p] * hx[p] + ny[p] * hy[p] + nz[p] * hz[p], 2 * fu, &over);
                    SPANFX_COUNT(events, (uint64_t)(over & (nl[p] > 0)));
                }
            } else {
                const int64_t hx = u->H[k][0], hy = u->H[k][1], hz = u->H[k][2];
                for (int64_t p = 0; p < m; p++) {
                    int over;
                    x[p] = clamp01(u, rnd, nx[p] * hx + ny[p] * hy + nz[p] * hz, 2 * fu, &over);
                    SPANFX_COUNT(events, (uint64_t)(over & (nl[p] > 0)));
                }
            }
            power_block(pw, pw->method, x, m, y);
            for (int64_t p = 0; p < m; p++) y[p] = nl[p] > 0 ? y[p] : 0;
        }
        for (int ch = 0; ch < nch; ch++) {
            const int64_t dc = mat->diffuse[k][ch], sc = mat->specular[k][ch];
            int64_t *a = acc[ch];
            if (mat->has_specular)
                for (int64_t p = 0; p < m; p++) a[p] += dc * d[p] + sc * y[p];
            else
                for (int64_t p = 0; p < m; p++) a[p] += dc * d[p];
        }
    }
    const fx_fmt ofmt = fx_sq(2, u->fo);
    const int shift = u->cf + u->pf - u->fo;
    for (int ch = 0; ch < nch; ch++)
        for (int64_t p = 0; p < m; p++) out[ch][p0 + p] = fx_narrow(acc[ch][p], shift, ofmt, rnd, FX_SAT, &events);
    SPANFX_COUNT(*sat, events);
}

FX_ALWAYS_INLINE void shade_all(const spanfx_shader_unit *u, fx_round rnd, const spanfx_power_unit *pw,
                                const spanfx_material_regs *m, const int64_t *const nrm[3],
                                const spanfx_light_vectors *lights, int64_t n, int64_t *const out[3], uint64_t *sat)
{
    for (int64_t p0 = 0; p0 < n; p0 += SHADE_BLOCK)
        shade_block(u, rnd, pw, m, nrm, lights, p0, n - p0 < SHADE_BLOCK ? n - p0 : SHADE_BLOCK, out, sat);
}

void spanfx_shader_run(const spanfx_shader_unit *u, const spanfx_power_unit *pw, const spanfx_material_regs *m,
                       const int64_t *const nrm[3], const spanfx_light_vectors *lights, int64_t n,
                       int64_t *const out[3], spanfx_counters *c)
{
    uint64_t *sat = &c->sat[SPANFX_UNIT_SHADER];
    switch (u->rnd) {
    case FX_TRUNC: shade_all(u, FX_TRUNC, pw, m, nrm, lights, n, out, sat); break;
    case FX_HALF_UP: shade_all(u, FX_HALF_UP, pw, m, nrm, lights, n, out, sat); break;
    default: shade_all(u, FX_HALF_EVEN, pw, m, nrm, lights, n, out, sat); break;
    }
}
