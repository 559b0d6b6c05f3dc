/* shader.h: the per-pixel shader of the Phong path: ambient + diffuse + specular, summed over
 * the lights.
 *
 * Inputs: the normalised normal N' (sQ1.fu, fu = unit_frac_bits); per light its unit vector L
 * toward it and the half vector H = normalize(L + V), sQ1.fu: constants of the frame for a
 * directional light and an infinite viewer (V = (0, 0, 1)), or per pixel, interpolated and
 * normalised like the normal, for a point light or a local viewer; per material, the premultiplied
 * colours A = ka * ambient light, D_k = kd * light_k, S_k = ks * light_k in the boundary colour
 * format uQ(color_int_bits).(cf), and the shininess n.
 *
 *   d_k = max(0, N'.L_k)                       narrowed to uQ1.pf (pf = power_frac_bits)
 *   x_k = max(0, N'.H_k)              (Blinn)  or max(0, R.V) = max(0, 2 (N'.L_k) N'_z - L_kz) (Phong)
 *   c   = A + sum_k D_k d_k + [d_k > 0] S_k x_k^n   (x^n by the power unit, power.h)
 * Dot products are exact (2 fu fraction bits); each narrowing to pf bits uses shade_round and
 * saturates at 1 (an approximate normaliser can make |N'| > 1): sat[shader] counts it. The sum
 * is exact at cf + pf bits, then narrowed to sQ2.(shade_frac_bits) with shade_round, saturating
 * (sat[shader]); the output quantiser clamps it to [0, 1].
 *
 * Error: the dot products carry the normal's error (|dN'| |L|), plus half an LSB of pf per
 * narrowing; the colour sum adds half an LSB of shade_frac_bits. With exact normaliser and power
 * units and wide formats the Phong path matches the reference within the output quantisation
 * (tests/test_phong.py states and checks the bound). tests/c/test_blocks.c checks the block
 * loops against this contract read a pixel at a time, over random designs.
 *
 * Cycles: the dot products of all lights run in parallel: one pixel per clock.
 */
#ifndef SPANFX_SHADER_H
#define SPANFX_SHADER_H

#include <stdint.h>

#include "counters.h"
#include "design.h"
#include "power.h"
#include "quant.h"

#define SPANFX_MAX_LIGHTS 4

typedef struct spanfx_shader_unit {
    int fu, pf, cf, fo;   /* unit vectors, power input, colour codes, output fraction bits */
    int phong;            /* 1: (R.V)^n, 0: (N.H)^n */
    fx_round rnd;
    int n_lights;
    int channels;         /* colour channels: 3, or 1 for a grey stream (presence.h) */
    int64_t L[SPANFX_MAX_LIGHTS][3];
    int64_t H[SPANFX_MAX_LIGHTS][3];
    int kernel;           /* 1: calls the kernel takes eight pixels at a time (shade256.h) */
} spanfx_shader_unit;

typedef struct spanfx_material_regs {
    int64_t ambient[3];
    int64_t diffuse[SPANFX_MAX_LIGHTS][3];
    int64_t specular[SPANFX_MAX_LIGHTS][3];
    int has_specular;     /* any specular colour non-zero: the power unit works */
} spanfx_material_regs;

/* light, half: n_lights x 3 codes sQ1.unit_frac_bits (may be NULL when n_lights is 0). */
void spanfx_shader_init(spanfx_shader_unit *u, const spanfx_design *d, int n_lights, const int64_t *light,
                        const int64_t *half, int channels);

/* Per-pixel light vectors of a span: for light k, lv[k][i] and hv[k][i] are the channel arrays
 * of L and H (sQ1.fu), or lv[k][0] is NULL when light k uses the frame constants. */
typedef struct spanfx_light_vectors {
    const int32_t *lv[SPANFX_MAX_LIGHTS][3];
    const int32_t *hv[SPANFX_MAX_LIGHTS][3];
} spanfx_light_vectors;

/* Shades n pixels: N' in three channel arrays, out colour in u->channels channel arrays
 * (sQ2.fo; a grey chip computes out[0] only). lights may be NULL when every light is a frame
 * constant. */
void spanfx_shader_run(const spanfx_shader_unit *u, const spanfx_power_unit *pw, const spanfx_material_regs *m,
                       const int32_t *const nrm[3], const spanfx_light_vectors *lights, int64_t n,
                       int64_t *const out[3], spanfx_counters *c);

/* spanfx_shader_run, then the output quantiser q (quant.h) of its colours into rgb interleaved
 * (spanfx_quant_rgb, its clamps counted in sat[output]): in one pass where the kernel
 * (shade256.h) takes the call, else the two a block at a time. The same codes and counts either
 * way (tests/c/test_blocks.c). */
void spanfx_shade_codes(const spanfx_shader_unit *u, const spanfx_power_unit *pw, const spanfx_material_regs *m,
                        const int32_t *const nrm[3], const spanfx_light_vectors *lights, int64_t n,
                        const spanfx_quant_unit *q, uint16_t *rgb, spanfx_counters *c);

#endif
