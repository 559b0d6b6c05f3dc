/* The block loops of the Phong path (normaliser, shader, span DDA, quantiser), which run many
 * pixels at a time in vector code, against a pixel-at-a-time reading of each unit's contract
 * (normalise.h, shader.h, spandda.h, quant.h) written with the scalar helpers: codes and
 * counts identical over random designs (every method and rounding mode, narrow and wide
 * formats, including designs whose scaling shift would be negative) and random inputs
 * (saturating, degenerate and ordinary). tests/test_bitexact.py runs the same images through
 * the builds of every x86-64 level. */
#define _POSIX_C_SOURCE 200112L
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../../rtl_model/norm256.h"
#include "../../rtl_model/normalise.h"
#include "../../rtl_model/quant.h"
#include "../../rtl_model/shade256.h"
#include "../../rtl_model/shader.h"
#include "../../rtl_model/spandda.h"
#include "check.h"

enum { N = 300 };

static int pick(int lo, int hi) { return lo + (int)(check_rand() % (unsigned long long)(hi - lo + 1)); }

/* ---- normaliser, one pixel ---- */

static void rsqrt_pixel(const spanfx_norm_unit *u, uint64_t S, int64_t *R, int *e)
{
    const int fr = u->fr, fs = u->fs, k = u->k;
    const int64_t one = INT64_C(1) << fr;
    const int64_t s_at = fr >= fs ? (int64_t)(S << (fr - fs)) : (int64_t)(S >> (fs - fr));
    *e = 0;
    switch (u->method) {
    case SPANFX_NORM_NONE: *R = one; return;
    case SPANFX_NORM_TAYLOR1: {
        int64_t r = fx_floor_shr(3 * one - s_at, 1);
        *R = r < 0 ? 0 : r;
        return;
    }
    case SPANFX_NORM_TAYLOR2: {
        int64_t x = s_at - one, r = one - fx_floor_shr(x, 1) + fx_floor_shr(3 * x * x, fr + 3);
        *R = r < 0 ? 0 : r;
        return;
    }
    default: break;
    }
    const int t = fx_bitlen(S), q = (t + 1) / 2, sh = 2 * q - k;
    const int64_t top = (int64_t)(sh >= 0 ? S >> sh : S << -sh);
    const int64_t j = top - (1 << (k - 2));
    *e = fs / 2 - q;
    if (u->method == SPANFX_NORM_LUT) {
        *R = u->lut[j];
    } else if (u->method == SPANFX_NORM_LUT_LERP) {
        int64_t a = u->lut[j], b = u->lut[j + 1];
        *R = a + (sh > 0 ? fx_floor_shr((b - a) * (int64_t)(S & ((UINT64_C(1) << sh) - 1u)), sh) : 0);
    } else {
        const int g = fr + 2;
        const int64_t M = (int64_t)(2 * q <= g ? S << (g - 2 * q) : S >> (2 * q - g));
        int64_t y = u->lut[j];
        for (int it = 0; it < u->iterations; it++) {
            int64_t tt = 3 * one - ((M * ((y * y) >> fr)) >> g);
            y = (y * (tt < 0 ? 0 : tt)) >> (fr + 1);
        }
        *R = y;
    }
}

static void norm_pixel(const spanfx_norm_unit *u, const int64_t in[3], int32_t out[3], uint64_t *sat, uint64_t *degen)
{
    const fx_fmt nin = fx_sq(1, u->fn), nout = fx_sq(1, u->fu);
    int64_t v[3];
    uint64_t sum = 0;
    for (int i = 0; i < 3; i++) {
        v[i] = fx_narrow(in[i], 0, nin, FX_TRUNC, FX_SAT, sat);
        sum += (uint64_t)(v[i] * v[i]);
    }
    const uint64_t S = (uint64_t)fx_narrow((int64_t)(sum >> (2 * u->fn - u->fs)), 0, fx_uq(2, u->fs), FX_TRUNC, FX_SAT, sat);
    if (S == 0) {
        (*degen)++;
        out[0] = out[1] = out[2] = 0;
        return;
    }
    if (u->method == SPANFX_NORM_EXACT) {
        /* rint rounds ties to even in the default rounding mode */
        const double len = sqrt((double)(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
        for (int i = 0; i < 3; i++)
            out[i] = (int32_t)fx_narrow((int64_t)rint(ldexp((double)v[i] / len, u->fu)), 0, nout, FX_TRUNC, FX_SAT, sat);
        return;
    }
    int64_t R;
    int e;
    rsqrt_pixel(u, S, &R, &e);
    for (int i = 0; i < 3; i++)
        out[i] = (int32_t)fx_narrow(v[i] * R, u->fn + u->fr - u->fu - e, nout, u->rnd, FX_SAT, sat);
}

static spanfx_design random_norm_design(int method)
{
    spanfx_design d;
    spanfx_design_set_default(&d);
    d.norm_method = method;
    d.normal_frac_bits = 8;
    d.normal_dda_frac_bits = pick(8, 28);
    d.norm_sq_frac_bits = 2 * pick(4, 12);
    if (d.norm_sq_frac_bits > 2 * d.normal_dda_frac_bits) d.norm_sq_frac_bits = 2 * d.normal_dda_frac_bits;
    d.norm_frac_bits = pick(8, 24);
    d.unit_frac_bits = pick(6, 16);
    d.norm_lut_bits = pick(2, 12);
    if (d.norm_lut_bits > d.norm_sq_frac_bits) d.norm_lut_bits = d.norm_sq_frac_bits;
    d.norm_nr_iterations = pick(0, 3);
    d.norm_round = pick(0, 2);
    if (check_rand() % 4 == 0) {
        /* narrow input and mantissa, wide output: N_i R needs a left shift for short normals */
        d.normal_dda_frac_bits = pick(8, 10);
        d.norm_frac_bits = pick(8, 10);
        d.unit_frac_bits = pick(14, 16);
        d.norm_sq_frac_bits = 16;
        d.norm_lut_bits = pick(2, 8);
    } else if (check_rand() % 6 == 0) {
        /* the widest input and mantissa: N_i R beyond 2^52, where the kernel scales in 64-bit
         * integer lanes instead of doubles */
        d.normal_dda_frac_bits = pick(26, 28);
        d.norm_frac_bits = pick(23, 24);
    }
    return d;
}

/* random normal-register values: unit-ish, long, saturating, beyond 32 bits (a register's
 * integer bits; its low 32 bits anything), short (a few LSB of N.N), tiny (degenerate), zero */
static int64_t random_component(int fn, int fs)
{
    const int64_t one = INT64_C(1) << fn, few = INT64_C(1) << (fn - fs / 2 + 2);
    switch (check_rand() % 9) {
    case 0: return (int64_t)(check_rand() % (unsigned long long)(8 * one)) - 4 * one;
    case 8: return (check_rand() % 2 ? 1 : -1) * ((INT64_C(1) << 32) + (int64_t)(check_rand() % (unsigned long long)one));
    case 1: return (int64_t)(check_rand() % 5) - 2;
    case 2: return 0;
    case 3: return (int64_t)(check_rand() % (unsigned long long)(2 * few + 1)) - few;
    default: return (int64_t)(check_rand() % (unsigned long long)(2 * one + 1)) - one;
    }
}

static int cpu_avx2(void)
{
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2");
#else
    return 0;
#endif
}

/* With `kernel` the unit draws the blocks it can with the AVX2 kernel (norm256.h) where the
 * processor has it; without, SPANFX_NORM256=0 keeps the block loops. */
static void normaliser(int kernel)
{
    static int64_t in[3][N];
    static int32_t out[3][N];
    int mismatched = 0, designs = 0, kernel_designs = 0, lerp_designs = 0, wide_designs = 0;
    if (kernel)
        unsetenv("SPANFX_NORM256");
    else
        setenv("SPANFX_NORM256", "0", 1);
    for (int trial = 0; trial < 2100; trial++) {
        spanfx_design d = random_norm_design(trial % 7);
        char err[256];
        if (spanfx_design_check(&d, err, sizeof err) != 0) continue;
        designs++;
        spanfx_norm_unit u;
        spanfx_norm_init(&u, &d);
        kernel_designs += u.kernel != 0;
        lerp_designs += u.kernel && d.norm_method == SPANFX_NORM_LUT_LERP;
#if SPANFX_NORM256
        wide_designs += u.kernel == NORM256_WIDE;
#endif
        const int n = pick(1, N);
        /* the kinds of every pixel mixed; all unit-ish (blocks inside the input and N.N
         * formats, which skip the clamps); unit-ish with one pixel of any kind (a rare event in
         * an otherwise clean block); long but inside sQ1.fn (N.N saturates alone); unit-ish with
         * a third of the pixels zero (degenerate pixels anywhere in a clean block); small odd
         * numbers times powers of two (N_i R then often lands halfway between two codes, at
         * any shift: the rounding modes' ties) */
        const int profile = trial / 7 % 6;
        const int64_t one = INT64_C(1) << u.fn;
        for (int p = 0; p < n; p++)
            for (int i = 0; i < 3; i++)
                in[i][p] = profile == 0   ? random_component(u.fn, u.fs)
                           : profile == 3 ? (int64_t)(check_rand() % (unsigned long long)(4 * one)) - 2 * one
                                          : (int64_t)(check_rand() % (unsigned long long)(2 * one + 1)) - one;
        if (profile == 2) {
            const int p = pick(0, n - 1);
            for (int i = 0; i < 3; i++) in[i][p] = random_component(u.fn, u.fs);
        }
        if (profile == 4)
            for (int p = 0; p < n; p++)
                if (check_rand() % 3 == 0)
                    for (int i = 0; i < 3; i++) in[i][p] = 0;
        if (profile == 5)
            for (int p = 0; p < n; p++)
                for (int i = 0; i < 3; i++) {
                    const int64_t mag = (int64_t)(2 * (check_rand() % 4) + 1) << pick(0, u.fn - 2);
                    in[i][p] = check_rand() % 2 ? mag : -mag;
                }
        const int64_t *const ip[3] = {in[0], in[1], in[2]};
        int32_t *const op[3] = {out[0], out[1], out[2]};
        spanfx_counters c;
        memset(&c, 0, sizeof c);
        spanfx_norm_run(&u, ip, n, op, &c);
        uint64_t sat = 0, degen = 0;
        int bad = 0;
        for (int p = 0; p < n; p++) {
            const int64_t v[3] = {in[0][p], in[1][p], in[2][p]};
            int32_t o[3];
            norm_pixel(&u, v, o, &sat, &degen);
            bad += o[0] != out[0][p] || o[1] != out[1][p] || o[2] != out[2][p];
        }
        bad += sat != c.sat[SPANFX_UNIT_NORMALISE] || degen != c.norm_degenerate;
        if (bad && mismatched++ < 5)
            CHECK(0, "normaliser kernel %d method %d fn %d fs %d fr %d fu %d k %d it %d round %d: %d mismatches",
                  u.kernel, d.norm_method, d.normal_dda_frac_bits, d.norm_sq_frac_bits, d.norm_frac_bits,
                  d.unit_frac_bits, d.norm_lut_bits, d.norm_nr_iterations, d.norm_round, bad);
        else
            CHECK(!bad, "normaliser block = pixel");
    }
    CHECK(designs > 1500, "random normaliser designs valid (%d)", designs);
    /* the kernel takes the table methods' designs with N.N at most 22 fraction bits */
    if (kernel && cpu_avx2()) {
        CHECK(kernel_designs > designs / 5, "normaliser kernel drew %d of %d designs", kernel_designs, designs);
        CHECK(lerp_designs > designs / 30, "normaliser kernel interpolated in %d of %d designs", lerp_designs, designs);
        CHECK(wide_designs > designs / 60 && wide_designs < kernel_designs / 2,
              "normaliser kernel scaled %d of its %d designs in 64-bit lanes", wide_designs, kernel_designs);
    } else {
        CHECK(kernel_designs == 0, "normaliser kernel off: %d designs drew with it", kernel_designs);
    }
}

/* ---- shader, one pixel ---- */

static int64_t clamp01_pixel(int64_t v, int frac, int pf, fx_round rnd, int *over)
{
    const int64_t one = INT64_C(1) << pf;
    if (v <= 0) {
        *over = 0;
        return 0;
    }
    const int64_t x = fx_narrow(v, frac - pf, fx_uq(1, pf), rnd, FX_SAT, NULL);
    *over = x > one;
    return x > one ? one : x;
}

static void shade_pixel(const spanfx_shader_unit *u, const spanfx_power_unit *pw, const spanfx_material_regs *m,
                        const int64_t n[3], const int64_t (*L)[3], const int64_t (*H)[3], int64_t out[3], uint64_t *sat)
{
    const int fu = u->fu, pf = u->pf;
    int64_t acc[3];
    for (int ch = 0; ch < 3; ch++) acc[ch] = m->ambient[ch] << pf;
    for (int k = 0; k < u->n_lights; k++) {
        const int64_t nl = n[0] * L[k][0] + n[1] * L[k][1] + n[2] * L[k][2];
        int over;
        const int64_t d = clamp01_pixel(nl, 2 * fu, pf, u->rnd, &over);
        *sat += (uint64_t)over;
        int64_t y = 0;
        if (m->has_specular) {
            const int64_t x = u->phong ? clamp01_pixel(2 * nl * n[2] - L[k][2] * (INT64_C(1) << (2 * fu)), 3 * fu, pf, u->rnd, &over)
                                       : clamp01_pixel(n[0] * H[k][0] + n[1] * H[k][1] + n[2] * H[k][2], 2 * fu, pf,
                                                       u->rnd, &over);
            if (nl > 0) {
                *sat += (uint64_t)over;
                y = spanfx_power_eval(pw, x);
            }
        }
        for (int ch = 0; ch < 3; ch++) acc[ch] += m->diffuse[k][ch] * d + m->specular[k][ch] * y;
    }
    for (int ch = 0; ch < u->channels; ch++)
        out[ch] = fx_narrow(acc[ch], u->cf + pf - u->fo, fx_sq(2, u->fo), u->rnd, FX_SAT, sat);
}

static int64_t random_unit(int fu)
{
    const int64_t one = INT64_C(1) << fu;
    return (int64_t)(check_rand() % (unsigned long long)(2 * one + 1)) - one; /* up to |N'_i| = 1 each */
}

/* With `kernel` the unit shades the calls it can with the AVX2 kernel (shade256.h) where the
 * processor has it; without, SPANFX_SHADE256=0 keeps the block loops. */
static void shader(int kernel)
{
    static int32_t nv[3][N], lv[SPANFX_MAX_LIGHTS][6][N];
    static int64_t out[3][N];
    int mismatched = 0, designs = 0, kernel_calls = 0, lerp_calls = 0, squaring_calls = 0, usual_calls = 0, usual_grey_calls = 0;
    int shows[2] = {0, 0}; /* dim usual kernel calls, grey and colour, whose codes the specular term changed */
    if (kernel)
        unsetenv("SPANFX_SHADE256");
    else
        setenv("SPANFX_SHADE256", "0", 1);
    for (int trial = 0; trial < 1500; trial++) {
        spanfx_design d;
        spanfx_design_set_default(&d);
        d.unit_frac_bits = pick(6, 16);
        d.power_frac_bits = pick(8, 16);
        d.power_lut_bits = pick(2, d.power_frac_bits - 1 < 12 ? d.power_frac_bits - 1 : 12);
        d.power_method = pick(0, 4);
        d.color_frac_bits = pick(4, 16);
        d.dda_frac_bits = 24;
        d.shade_frac_bits = pick(8, 20);
        d.shade_model = pick(0, 1);
        d.shade_round = pick(0, 2);
        /* a third of the trials the usual chip: Blinn, the power table (looked up or
         * interpolated) or squaring in turn, the lights constant, formats whose colour sums
         * fit 32 bits (the kernel's calls, where it runs) */
        const int usual = trial % 3 == 0;
        if (usual) {
            d.unit_frac_bits = pick(6, 13);
            d.power_frac_bits = pick(8, 12);
            d.power_lut_bits = pick(2, d.power_frac_bits - 1);
            static const int usual_power[3] = {SPANFX_POW_LUT, SPANFX_POW_LUT_LERP, SPANFX_POW_SQUARING};
            d.power_method = usual_power[trial / 3 % 3];
            d.color_frac_bits = pick(4, 12);
            d.shade_model = 0;
        }
        char err[256];
        if (spanfx_design_check(&d, err, sizeof err) != 0) continue;
        designs++;
        /* half the usual trials one light and a dim material: each of its colours' terms at
         * most a third, so that no clamp hides the specular term (a body that left it out
         * would draw other codes) */
        const int dim = usual && trial / 4 % 2 == 0;
        const int fu = d.unit_frac_bits, nl = dim ? 1 : pick(1, SPANFX_MAX_LIGHTS), n = pick(1, N);
        int64_t L[SPANFX_MAX_LIGHTS][3], Hc[SPANFX_MAX_LIGHTS][3];
        for (int k = 0; k < nl; k++)
            for (int i = 0; i < 3; i++) L[k][i] = random_unit(fu), Hc[k][i] = random_unit(fu);
        spanfx_shader_unit u;
        const int channels = trial % 4 == 3 ? 1 : 3; /* a grey chip shades one channel */
        spanfx_shader_init(&u, &d, nl, &L[0][0], &Hc[0][0], channels);
        spanfx_power_unit pw;
        spanfx_power_init(&pw, &d);
        spanfx_power_load(&pw, dim ? pick(1, 8) : pick(1, 200)); /* a dim material's highlight broad */
        spanfx_material_regs m;
        memset(&m, 0, sizeof m);
        const int64_t cmax = dim ? (INT64_C(1) << d.color_frac_bits) / 3
                                 : (INT64_C(1) << (d.color_frac_bits + d.color_int_bits)) - 1;
        for (int ch = 0; ch < 3; ch++) {
            m.ambient[ch] = (int64_t)(check_rand() % (unsigned long long)(cmax + 1));
            for (int k = 0; k < nl; k++) {
                m.diffuse[k][ch] = (int64_t)(check_rand() % (unsigned long long)(cmax + 1));
                m.specular[k][ch] = trial % 5 ? (int64_t)(check_rand() % (unsigned long long)(cmax + 1)) : 0;
                if (dim && m.specular[k][ch]) m.specular[k][ch] = cmax / 2 + m.specular[k][ch] / 2;
                m.has_specular |= m.specular[k][ch] != 0;
            }
        }
        /* every other trial, some lights come per pixel (point lights, a local viewer) */
        spanfx_light_vectors vec;
        memset(&vec, 0, sizeof vec);
        const int interp = !usual && trial % 2;
        for (int k = 0; k < nl; k++) {
            const int per_pixel = interp && (k % 2 == 0);
            for (int i = 0; i < 3; i++) {
                vec.lv[k][i] = per_pixel ? lv[k][i] : NULL;
                vec.hv[k][i] = per_pixel ? lv[k][3 + i] : NULL;
            }
        }
        /* every other trial, vectors of at most unit length: dot products that never reach 1,
         * so blocks the clamps pass without counting */
        const int halve = trial / 2 % 2;
        for (int p = 0; p < n; p++) {
            for (int i = 0; i < 3; i++) nv[i][p] = (int32_t)(random_unit(fu) / (1 + halve));
            for (int k = 0; k < nl; k++)
                for (int i = 0; i < 6; i++) lv[k][i][p] = (int32_t)(random_unit(fu) / (1 + halve));
        }
        const int32_t *const np[3] = {nv[0], nv[1], nv[2]};
        int64_t *const op[3] = {out[0], out[1], out[2]};
        spanfx_counters c;
        memset(&c, 0, sizeof c);
        spanfx_shader_run(&u, &pw, &m, np, interp ? &vec : NULL, n, op, &c);
#if SPANFX_SHADE256
        const int in_kernel = u.kernel && shade256_fits(&u, &pw, &m, interp ? &vec : NULL);
        kernel_calls += in_kernel;
        lerp_calls += in_kernel && m.has_specular && d.power_method == SPANFX_POW_LUT_LERP;
        squaring_calls += in_kernel && m.has_specular && d.power_method == SPANFX_POW_SQUARING;
        /* the usual Phong chip's body of its own in the kernel's codes (shade256_codes_run) */
        usual_calls += in_kernel && channels == 3 && nl == 1 && m.has_specular && d.power_method == SPANFX_POW_LUT;
        usual_grey_calls += in_kernel && channels == 1 && nl == 1 && m.has_specular && d.power_method == SPANFX_POW_LUT;
#endif
        uint64_t sat = 0;
        int bad = 0;
        for (int p = 0; p < n; p++) {
            const int64_t nn[3] = {nv[0][p], nv[1][p], nv[2][p]};
            int64_t Lp[SPANFX_MAX_LIGHTS][3], Hp[SPANFX_MAX_LIGHTS][3], o[3];
            for (int k = 0; k < nl; k++)
                for (int i = 0; i < 3; i++) {
                    Lp[k][i] = vec.lv[k][0] && interp ? lv[k][i][p] : L[k][i];
                    Hp[k][i] = vec.lv[k][0] && interp ? lv[k][3 + i][p] : Hc[k][i];
                }
            shade_pixel(&u, &pw, &m, nn, Lp, Hp, o, &sat);
            for (int ch = 0; ch < channels; ch++) bad += o[ch] != out[ch][p];
        }
        bad += sat != c.sat[SPANFX_UNIT_SHADER];
        /* the shader and the output quantiser in one call: the codes and counts of the two */
        {
            static const int obits[4] = {8, 10, 12, 16};
            spanfx_quant_unit q;
            spanfx_quant_init(&q, d.shade_frac_bits, obits[pick(0, 3)], (fx_round)pick(0, 2));
            static uint16_t rgb2[3 * N], rgb1[3 * N];
            const int64_t *const cq[3] = {out[0], out[1], out[2]};
            uint64_t qsat = 0;
            spanfx_quant_rgb(&q, cq, channels, n, rgb1, &qsat);
            spanfx_counters c2;
            memset(&c2, 0, sizeof c2);
            spanfx_shade_codes(&u, &pw, &m, np, interp ? &vec : NULL, n, &q, rgb2, &c2);
            bad += memcmp(rgb1, rgb2, (size_t)(3 * n) * sizeof *rgb1) != 0;
            bad += c2.sat[SPANFX_UNIT_SHADER] != c.sat[SPANFX_UNIT_SHADER] || c2.sat[SPANFX_UNIT_OUTPUT] != qsat;
#if SPANFX_SHADE256
            if (dim && in_kernel && nl == 1 && m.has_specular && d.power_method == SPANFX_POW_LUT) {
                spanfx_material_regs matte = m;
                memset(matte.specular, 0, sizeof matte.specular);
                matte.has_specular = 0;
                static uint16_t rgb3[3 * N];
                spanfx_counters c3;
                memset(&c3, 0, sizeof c3);
                spanfx_shade_codes(&u, &pw, &matte, np, NULL, n, &q, rgb3, &c3);
                shows[channels == 3] += memcmp(rgb3, rgb2, (size_t)(3 * n) * sizeof *rgb3) != 0;
            }
#endif
        }
        if (bad && mismatched++ < 5)
            CHECK(0, "shader kernel %d fu %d pf %d k %d power %d cf %d fo %d model %d round %d lights %d interp %d "
                  "channels %d: %d mismatches", u.kernel, fu, d.power_frac_bits, d.power_lut_bits, d.power_method,
                  d.color_frac_bits, d.shade_frac_bits, d.shade_model, d.shade_round, nl, interp, channels, bad);
        else
            CHECK(!bad, "shader block = pixel");
    }
    CHECK(designs > 1000, "random shader designs valid (%d)", designs);
    if (kernel && cpu_avx2()) {
        CHECK(kernel_calls > designs / 5, "shader kernel shaded %d of %d calls", kernel_calls, designs);
        CHECK(lerp_calls > designs / 20, "shader kernel interpolated the power table in %d of %d calls", lerp_calls,
              designs);
        CHECK(squaring_calls > designs / 20, "shader kernel squared in %d of %d calls", squaring_calls, designs);
        CHECK(usual_calls > designs / 200, "shader kernel drew the usual chip in %d of %d calls", usual_calls, designs);
        CHECK(usual_grey_calls > designs / 1000, "shader kernel drew the usual grey chip in %d of %d calls",
              usual_grey_calls, designs);
        CHECK(shows[1] > designs / 100 && shows[0] > designs / 500,
              "the specular term changed the usual chip's codes in %d colour and %d grey calls of %d", shows[1], shows[0],
              designs);
    } else {
        CHECK(kernel_calls == 0, "shader kernel off: %d calls shaded with it", kernel_calls);
    }
}

/* ---- span DDA and quantiser, one pixel ---- */

static void dda_and_quant(void)
{
    static int64_t vals[N];
    static uint16_t codes[3 * N];
    int bad = 0;
    for (int trial = 0; trial < 3000; trial++) {
        const int ib = pick(1, 8), fb = pick(8, 32);
        const fx_fmt reg = fx_sq(ib, fb);
        const int64_t c = fx_wrap((int64_t)(check_rand() >> 8), reg), g = fx_wrap((int64_t)(check_rand() >> 8), reg);
        const int64_t gs = trial % 3 ? fx_floor_shr(g, pick(0, 20)) : g; /* small gradients, and any */
        const int n = pick(1, N);
        spanfx_span_run(c, gs, n, reg, vals);
        int64_t acc = c;
        for (int k = 0; k < n; k++) {
            bad += vals[k] != acc;
            acc = fx_add_wrap(acc, gs, reg);
        }
        spanfx_quant_unit q;
        static const int obs[] = {8, 10, 12, 16};
        spanfx_quant_init(&q, fb, obs[trial % 4], (fx_round)(trial % 3));
        const int stride = trial % 2 ? 3 : 1;
        uint64_t sat = 0, want_sat = 0;
        spanfx_quant_run(&q, vals, n, codes, stride, &sat);
        for (int k = 0; k < n; k++) {
            const int64_t t = fx_u2s((uint64_t)vals[k] << q.out_bits) - vals[k];
            int64_t code = fx_shr(t, q.frac_bits, q.rnd);
            want_sat += (uint64_t)(code < 0 || code > q.max_code);
            code = code < 0 ? 0 : code > q.max_code ? q.max_code : code;
            bad += codes[k * stride] != (uint16_t)code;
        }
        bad += sat != want_sat;
        /* interleaved RGB of three channels, or one driven onto all three */
        static int64_t v3[3][N];
        static uint16_t rgb[3 * N], one[N];
        const int channels = trial % 2 ? 3 : 1;
        for (int ch = 0; ch < 3; ch++)
            for (int k = 0; k < n; k++) v3[ch][k] = vals[(k + 7 * ch) % n];
        const int64_t *const vp[3] = {v3[0], v3[1], v3[2]};
        uint64_t sat3 = 0, sat1 = 0;
        spanfx_quant_rgb(&q, vp, channels, n, rgb, &sat3);
        for (int ch = 0; ch < channels; ch++) {
            spanfx_quant_run(&q, v3[ch], n, one, 1, &sat1);
            for (int k = 0; k < n; k++)
                for (int c3 = 0; c3 < 3; c3++)
                    if (channels == 3 ? c3 == ch : 1) bad += rgb[3 * k + c3] != one[k];
        }
        bad += sat3 != sat1;
    }
    CHECK(bad == 0, "span DDA and quantiser blocks = pixel (%d mismatches)", bad);
}

int main(void)
{
    normaliser(1);
    normaliser(0);
    shader(1);
    shader(0);
    dda_and_quant();
    return check_report("test_blocks");
}
