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

/* max(0, v) for v with `frac` fraction bits, narrowed to uQ1.pf, saturating at 1. */
static int64_t clamp01(const spanfx_shader_unit *u, int64_t v, int frac, uint64_t *sat)
{
    if (v <= 0) return 0;
    int64_t one = INT64_C(1) << u->pf;
    int64_t x = fx_shr(v, frac - u->pf, u->rnd);
    if (x > one) {
        (*sat)++;
        return one;
    }
    return x;
}

void spanfx_shader_run(const spanfx_shader_unit *u, const spanfx_power_unit *pw, const spanfx_material_regs *m,
                       const int64_t *const nrm[3], const spanfx_light_vectors *lights, int64_t n,
                       int64_t *const out[3], spanfx_counters *c)
{
    const fx_fmt ofmt = fx_sq(2, u->fo);
    const int sum_frac = u->cf + u->pf;
    uint64_t *sat = &c->sat[SPANFX_UNIT_SHADER];
    for (int64_t p = 0; p < n; p++) {
        const int64_t nx = nrm[0][p], ny = nrm[1][p], nz = nrm[2][p];
        int64_t acc[3];
        for (int ch = 0; ch < u->channels; ch++) acc[ch] = m->ambient[ch] << u->pf;
        for (int k = 0; k < u->n_lights; k++) {
            int64_t Lp[3], Hp[3];
            const int64_t *L = u->L[k], *H = u->H[k];
            if (lights && lights->lv[k][0]) {
                for (int i = 0; i < 3; i++) {
                    Lp[i] = lights->lv[k][i][p];
                    Hp[i] = lights->hv[k][i][p];
                }
                L = Lp;
                H = Hp;
            }
            int64_t nl = nx * L[0] + ny * L[1] + nz * L[2];
            if (nl <= 0) continue;
            int64_t d = clamp01(u, nl, 2 * u->fu, sat);
            int64_t y = 0;
            if (m->has_specular) {
                int64_t x;
                if (u->phong) {
                    int64_t rv = 2 * nl * nz - (L[2] << (2 * u->fu));
                    x = clamp01(u, rv, 3 * u->fu, sat);
                } else {
                    x = clamp01(u, nx * H[0] + ny * H[1] + nz * H[2], 2 * u->fu, sat);
                }
                y = spanfx_power_eval(pw, x);
            }
            for (int ch = 0; ch < u->channels; ch++) acc[ch] += m->diffuse[k][ch] * d + m->specular[k][ch] * y;
        }
        for (int ch = 0; ch < u->channels; ch++) out[ch][p] = fx_narrow(acc[ch], sum_frac - u->fo, ofmt, u->rnd, FX_SAT, sat);
    }
}
