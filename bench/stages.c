/* stages.c: the Phong stage units alone, for `make bench`: the normaliser, shader and output
 * quantiser of the default design (lut_nr, Blinn, power table, one directional light) on one
 * 1920-pixel row of interpolated normals, in cache, best of many runs, in ns per pixel. Built
 * twice, with counters and without (-DSPANFX_NO_COUNTERS), so that the cost of counting shows
 * per unit without the rest of the frame around it. Prints one JSON object. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <time.h>

#include "design.h"
#include "normalise.h"
#include "power.h"
#include "quant.h"
#include "shader.h"

enum { N = 1920, CALLS = 100, RUNS = 200 };

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The units' state and data, set up once by main */
static spanfx_design d;
static spanfx_norm_unit nu;
static spanfx_shader_unit su;
static spanfx_power_unit pw;
static spanfx_material_regs mat;
static spanfx_quant_unit q;
static int64_t in[3][N], col[3][N];
static int32_t unit[3][N];
static uint16_t rgb[3 * N];
static spanfx_counters c;
static uint64_t qsat;

enum stage { NORMALISER, SHADER, QUANTISER };

static void run(enum stage st)
{
    const int64_t *const ip[3] = {in[0], in[1], in[2]};
    int32_t *const up[3] = {unit[0], unit[1], unit[2]};
    const int32_t *const np[3] = {unit[0], unit[1], unit[2]};
    int64_t *const cp[3] = {col[0], col[1], col[2]};
    const int64_t *const cq[3] = {col[0], col[1], col[2]};
    switch (st) {
    case NORMALISER: spanfx_norm_run(&nu, ip, N, up, &c); break;
    case SHADER: spanfx_shader_run(&su, &pw, &mat, np, NULL, N, cp, &c); break;
    case QUANTISER: spanfx_quant_rgb(&q, cq, 3, N, rgb, &qsat); break;
    }
}

/* The best of RUNS runs of CALLS calls, per pixel. */
static double best_ns(enum stage st)
{
    double best = 1e30;
    for (int r = 0; r < RUNS; r++) {
        const double t0 = now();
        for (int k = 0; k < CALLS; k++) run(st);
        const double t = now() - t0;
        best = t < best ? t : best;
    }
    return best / ((double)CALLS * N) * 1e9;
}

int main(void)
{
    spanfx_design_set_default(&d);
    d.power_method = SPANFX_POW_LUT;
    /* a row across a curved surface: the normal turns through about 100 degrees */
    spanfx_norm_init(&nu, &d);
    const double a[3] = {-0.6, 0.3, 0.74}, b[3] = {0.7, -0.2, 0.68};
    for (int p = 0; p < N; p++)
        for (int i = 0; i < 3; i++) in[i][p] = llround(ldexp(a[i] + (b[i] - a[i]) * p / N, nu.fn));
    const double l[3] = {0.3, 0.4, 0.866}, h[3] = {0.15, 0.2, 0.97};
    int64_t L[3], H[3];
    for (int i = 0; i < 3; i++) {
        L[i] = llround(ldexp(l[i], d.unit_frac_bits));
        H[i] = llround(ldexp(h[i], d.unit_frac_bits));
    }
    spanfx_shader_init(&su, &d, 1, L, H, 3);
    spanfx_power_init(&pw, &d);
    spanfx_power_load(&pw, 32);
    for (int ch = 0; ch < 3; ch++) {
        mat.ambient[ch] = llround(ldexp(0.1, d.color_frac_bits));
        mat.diffuse[0][ch] = llround(ldexp(0.6, d.color_frac_bits));
        mat.specular[0][ch] = llround(ldexp(0.3, d.color_frac_bits));
    }
    mat.has_specular = 1;
    spanfx_quant_init(&q, d.shade_frac_bits, d.out_bits, (fx_round)d.out_round);
    /* in order, so that each unit's input is the last one's output */
    const double norm_ns = best_ns(NORMALISER), shade_ns = best_ns(SHADER), quant_ns = best_ns(QUANTISER);
    printf("{\"normaliser\": %.4f, \"shader\": %.4f, \"quantiser\": %.4f}\n", norm_ns, shade_ns, quant_ns);
    return 0;
}
