/* design.c: the design point's field table, defaults and validation (contract in design.h). */
#include "design.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define ROUND_CHOICES "trunc,half_up,half_even"
#define F(name, kind, lo, hi, choices, doc) \
    { #name, kind, offsetof(spanfx_design, name), lo, hi, choices, doc }

static const spanfx_field fields[] = {
    F(width, SPANFX_FIELD_INT, 1, 8192, NULL, "frame width in pixels (at most 2^(coord_int_bits-1): a guard band of one screen)"),
    F(height, SPANFX_FIELD_INT, 1, 8192, NULL, "frame height in pixels (at most 2^(coord_int_bits-1))"),
    F(coord_int_bits, SPANFX_FIELD_AUTO, 8, 15, NULL, "integer bits of screen positions sQi.f (range +-2^i pixels); auto: the least the resolution allows"),
    F(subpixel_bits, SPANFX_FIELD_INT, 0, 8, NULL, "fraction bits of screen positions"),
    F(pos_round, SPANFX_FIELD_ENUM, 0, 2, ROUND_CHOICES, "rounding of host positions to subpixel codes"),
    F(prestep, SPANFX_FIELD_BOOL, 0, 1, NULL, "step start values from the plane origin to the first pixel centre"),
    F(color_int_bits, SPANFX_FIELD_INT, 0, 2, NULL, "integer bits of boundary colours uQi.f (saturating)"),
    F(color_frac_bits, SPANFX_FIELD_INT, 4, 16, NULL, "fraction bits of boundary colours"),
    F(color_round, SPANFX_FIELD_ENUM, 0, 2, ROUND_CHOICES, "rounding of host colours to boundary codes"),
    F(recip_method, SPANFX_FIELD_ENUM, 0, 1, "exact,nr", "reciprocal unit: restoring divider or table seed + Newton-Raphson"),
    F(recip_frac_bits, SPANFX_FIELD_INT, 8, 28, NULL, "fraction bits of the reciprocal mantissa uQ1.f"),
    F(recip_seed_bits, SPANFX_FIELD_INT, 2, 10, NULL, "index bits of the reciprocal seed table (nr)"),
    F(recip_iterations, SPANFX_FIELD_INT, 0, 4, NULL, "Newton-Raphson iterations after the seed (nr)"),
    F(dda_int_bits, SPANFX_FIELD_INT, 1, 8, NULL, "integer bits of gradients and DDA accumulators sQi.f (wrap-around)"),
    F(dda_frac_bits, SPANFX_FIELD_INT, 4, 32, NULL, "fraction bits of gradients and DDA accumulators (>= color_frac_bits)"),
    F(grad_round, SPANFX_FIELD_ENUM, 0, 2, ROUND_CHOICES, "rounding of gradient and prestep products"),
    F(out_bits, SPANFX_FIELD_INT, 8, 16, "8,10,12,16", "output code bits (unorm)"),
    /* half_even is not offered: codes are round(v (2^n - 1)) with 2^n - 1 odd, so the only tie in
     * [0, 1] is v = 1/2, which half_up and half_even both send to 2^(n-1) (docs/design.md) */
    F(out_round, SPANFX_FIELD_ENUM, 0, 1, "trunc,half_up", "rounding of the output quantiser"),
    F(normal_frac_bits, SPANFX_FIELD_INT, 4, 16, NULL, "fraction bits of boundary vertex normals sQ1.f"),
    F(normal_dda_int_bits, SPANFX_FIELD_INT, 1, 8, NULL, "integer bits of normal gradients and accumulators"),
    F(normal_dda_frac_bits, SPANFX_FIELD_INT, 8, 28, NULL, "fraction bits of normal gradients and accumulators (>= normal_frac_bits)"),
    F(norm_method, SPANFX_FIELD_ENUM, 0, 6, "exact,none,taylor1,taylor2,lut,lut_lerp,lut_nr", "normaliser method for 1/sqrt(N.N)"),
    F(norm_sq_frac_bits, SPANFX_FIELD_INT, 8, 24, "8,10,12,14,16,18,20,22,24", "fraction bits of N.N (uQ2.f, even)"),
    F(norm_frac_bits, SPANFX_FIELD_INT, 8, 24, NULL, "fraction bits of the 1/sqrt mantissa uQ1.f"),
    F(norm_lut_bits, SPANFX_FIELD_INT, 2, 12, NULL, "index bits of the normaliser table (3 2^(k-2) entries)"),
    F(norm_nr_iterations, SPANFX_FIELD_INT, 0, 3, NULL, "Newton-Raphson steps after the table seed (lut_nr)"),
    F(norm_round, SPANFX_FIELD_ENUM, 0, 2, ROUND_CHOICES, "rounding of the normalised components"),
    F(norm_pipelined, SPANFX_FIELD_BOOL, 0, 1, NULL, "normaliser accepts a pixel per clock (else one shared multiplier)"),
    F(unit_frac_bits, SPANFX_FIELD_INT, 6, 16, NULL, "fraction bits of unit vectors N', L, H (sQ1.f)"),
    F(shade_model, SPANFX_FIELD_ENUM, 0, 1, "blinn,phong", "specular model: Blinn (N.H)^n or Phong (R.V)^n"),
    F(power_method, SPANFX_FIELD_ENUM, 0, 4, "exact,lut,lut_lerp,squaring,schlick", "specular power unit method"),
    F(power_frac_bits, SPANFX_FIELD_INT, 8, 16, NULL, "fraction bits of x and x^n (uQ1.f)"),
    F(power_lut_bits, SPANFX_FIELD_INT, 2, 12, NULL, "log2 of the power table intervals (2^k + 1 entries, < power_frac_bits)"),
    F(power_pipelined, SPANFX_FIELD_BOOL, 0, 1, NULL, "power unit accepts a pixel per clock (else one shared multiplier)"),
    F(shade_frac_bits, SPANFX_FIELD_INT, 8, 20, NULL, "fraction bits of the shader's colour sum sQ2.f"),
    F(shade_round, SPANFX_FIELD_ENUM, 0, 2, ROUND_CHOICES, "rounding of the shader's narrowings"),
    F(clock_mhz, SPANFX_FIELD_REAL, 1, 10000, NULL, "design clock in MHz"),
    F(pixels_per_clock, SPANFX_FIELD_INT, 1, 16, "1,2,4,8,16", "span DDA lanes: pixels produced per clock"),
    F(setup_cycles, SPANFX_FIELD_INT, 1, 64, NULL, "fixed setup latency per primitive (sort, deltas, area)"),
    F(scanline_cycles, SPANFX_FIELD_INT, 1, 16, NULL, "edge walker cycles per scanline"),
    F(setup_overlap, SPANFX_FIELD_BOOL, 0, 1, NULL, "setup of the next primitive overlaps the raster of the current"),
    F(depth_test, SPANFX_FIELD_ENUM, 0, 2, "off,on,auto", "depth unit: on (z-buffer visibility), off (stream order), auto (present when primitives overlap on screen)"),
    F(depth_bits, SPANFX_FIELD_AUTO, 8, 24, NULL, "bits of the z-buffer uQ0.f (<= the accumulators' fraction bits); auto: as many as they carry, at most 24"),
    F(depth_func, SPANFX_FIELD_ENUM, 0, 4, "less,lequal,greater,gequal,always", "depth compare: a pixel is written when its z compares so against the buffer"),
    F(force_normalise, SPANFX_FIELD_BOOL, 0, 1, NULL, "keep the normaliser and shader in the chip even when no primitive is Phong (for comparison)"),
    F(force_power, SPANFX_FIELD_BOOL, 0, 1, NULL, "keep the specular power unit in the chip even when no material has a specular colour (for comparison)"),
    F(force_rgb, SPANFX_FIELD_BOOL, 0, 1, NULL, "keep three colour channels in the chip even for a grey scene (for comparison)"),
    F(interp, SPANFX_FIELD_ENUM, 0, 1, "affine,perspective", "attribute interpolation: affine in screen space, or perspective-correct (a/w and 1/w interpolated, divided per pixel)"),
    F(persp_method, SPANFX_FIELD_ENUM, 0, 2, "exact,recip,subdivide", "perspective division: correctly rounded divider, reciprocal table + Newton-Raphson and a multiply, or exact every persp_span pixels and affine between"),
    F(persp_frac_bits, SPANFX_FIELD_INT, 8, 24, NULL, "fraction bits of the vertex 1/w at the boundary uQ1.f, normalised to 1 at each primitive's nearest vertex (<= the accumulators' fraction bits)"),
    F(persp_span, SPANFX_FIELD_INT, 2, 64, "2,4,8,16,32,64", "pixels between exact divisions (persp_method subdivide)"),
    F(persp_recip_frac_bits, SPANFX_FIELD_INT, 8, 28, NULL, "fraction bits of the perspective reciprocal mantissa uQ1.f (persp_method recip)"),
    F(persp_recip_seed_bits, SPANFX_FIELD_INT, 2, 10, NULL, "index bits of the perspective reciprocal's seed table (persp_method recip)"),
    F(persp_recip_iterations, SPANFX_FIELD_INT, 0, 4, NULL, "Newton-Raphson steps of the perspective reciprocal (persp_method recip)"),
};

const spanfx_field *spanfx_design_fields(int *count)
{
    *count = (int)(sizeof fields / sizeof fields[0]);
    return fields;
}

void spanfx_design_set_default(spanfx_design *d)
{
    memset(d, 0, sizeof *d);
    d->width = 1280;
    d->height = 720;
    d->coord_int_bits = 0; /* auto */
    d->subpixel_bits = 4;
    d->pos_round = FX_HALF_EVEN;
    d->prestep = 1;
    d->color_int_bits = 1;
    d->color_frac_bits = 12;
    d->color_round = FX_HALF_EVEN;
    d->recip_method = SPANFX_RECIP_EXACT;
    d->recip_frac_bits = 24;
    d->recip_seed_bits = 6;
    d->recip_iterations = 2;
    d->dda_int_bits = 6;
    d->dda_frac_bits = 24;
    d->grad_round = FX_HALF_EVEN;
    d->out_bits = 8;
    d->out_round = FX_HALF_UP;
    d->normal_frac_bits = 12;
    d->normal_dda_int_bits = 6;
    d->normal_dda_frac_bits = 20;
    d->norm_method = 6; /* lut_nr */
    d->norm_sq_frac_bits = 16;
    d->norm_frac_bits = 16;
    d->norm_lut_bits = 6;
    d->norm_nr_iterations = 1;
    d->norm_round = FX_HALF_EVEN;
    d->norm_pipelined = 1;
    d->unit_frac_bits = 12;
    d->shade_model = 0;
    d->power_method = 2; /* lut_lerp */
    d->power_frac_bits = 12;
    d->power_lut_bits = 8;
    d->power_pipelined = 1;
    d->shade_frac_bits = 16;
    d->shade_round = FX_HALF_EVEN;
    d->clock_mhz = 500.0;
    d->pixels_per_clock = 1;
    d->setup_cycles = 4;
    d->scanline_cycles = 1;
    d->setup_overlap = 1;
    d->depth_test = 2; /* auto */
    d->depth_bits = 0; /* auto */
    d->depth_func = 0;
    d->force_normalise = 0;
    d->force_power = 0;
    d->force_rgb = 0;
    d->interp = SPANFX_INTERP_AFFINE;
    d->persp_method = SPANFX_PERSP_EXACT;
    d->persp_frac_bits = 16;
    d->persp_span = 16;
    d->persp_recip_frac_bits = 20;
    d->persp_recip_seed_bits = 6;
    d->persp_recip_iterations = 1;
}

int spanfx_coord_int_bits(const spanfx_design *d)
{
    if (d->coord_int_bits != 0) return d->coord_int_bits;
    const int32_t side = d->width > d->height ? d->width : d->height;
    int k = 0;
    while (k < 30 && (INT64_C(1) << k) < side) k++;
    return k + 1 < 8 ? 8 : k + 1;
}

int spanfx_depth_bits(const spanfx_design *d)
{
    if (d->depth_bits != 0) return d->depth_bits;
    int b = d->dda_frac_bits < d->normal_dda_frac_bits ? d->dda_frac_bits : d->normal_dda_frac_bits;
    return b < 24 ? b : 24;
}

static int in_list(long v, const char *list)
{
    const char *p = list;
    while (*p) {
        char *end;
        long x = strtol(p, &end, 10);
        if (end == p) return 0;
        if (x == v) return 1;
        p = *end == ',' ? end + 1 : end;
    }
    return 0;
}

int spanfx_design_check(const spanfx_design *d, char *err, size_t errlen)
{
    int n;
    const spanfx_field *f = spanfx_design_fields(&n);
    for (int i = 0; i < n; i++) {
        const char *p = (const char *)d + f[i].offset;
        double v;
        if (f[i].kind == SPANFX_FIELD_REAL) {
            memcpy(&v, p, sizeof v);
        } else {
            int32_t x;
            memcpy(&x, p, sizeof x);
            v = x;
        }
        if (f[i].kind == SPANFX_FIELD_AUTO && v == 0) continue;
        if (!(v >= f[i].min && v <= f[i].max)) {
            snprintf(err, errlen, "design field %s = %g is out of range [%g, %g] (%s)", f[i].name, v,
                     f[i].min, f[i].max, f[i].doc);
            return -1;
        }
        if ((f[i].kind == SPANFX_FIELD_INT || f[i].kind == SPANFX_FIELD_AUTO) && f[i].choices && !in_list((long)v, f[i].choices)) {
            snprintf(err, errlen, "design field %s = %g is not one of {%s}", f[i].name, v, f[i].choices);
            return -1;
        }
    }
    /* Positions span +-2^coord_int_bits: the screen plus a guard band as wide again, so a
     * vertex on the far screen edge (x = width) and primitives reaching past it stay exact. */
    const int ci = spanfx_coord_int_bits(d);
    long lim = 1L << (ci - 1);
    if (d->width > lim || d->height > lim) {
        snprintf(err, errlen,
                 "design fields width = %d, height = %d exceed 2^(coord_int_bits-1) = %ld: the screen and its guard "
                 "band would not fit sQ%d.%d",
                 (int)d->width, (int)d->height, lim, ci, (int)d->subpixel_bits);
        return -1;
    }
    if (d->dda_frac_bits < d->color_frac_bits) {
        snprintf(err, errlen, "design field dda_frac_bits = %d must be >= color_frac_bits = %d",
                 (int)d->dda_frac_bits, (int)d->color_frac_bits);
        return -1;
    }
    if (d->dda_int_bits < d->color_int_bits) {
        snprintf(err, errlen, "design field dda_int_bits = %d must be >= color_int_bits = %d",
                 (int)d->dda_int_bits, (int)d->color_int_bits);
        return -1;
    }
    if (d->recip_seed_bits > d->recip_frac_bits) {
        snprintf(err, errlen, "design field recip_seed_bits = %d must be <= recip_frac_bits = %d",
                 (int)d->recip_seed_bits, (int)d->recip_frac_bits);
        return -1;
    }
    if (d->normal_dda_frac_bits < d->normal_frac_bits) {
        snprintf(err, errlen, "design field normal_dda_frac_bits = %d must be >= normal_frac_bits = %d",
                 (int)d->normal_dda_frac_bits, (int)d->normal_frac_bits);
        return -1;
    }
    if (d->norm_sq_frac_bits > 2 * d->normal_dda_frac_bits) {
        snprintf(err, errlen, "design field norm_sq_frac_bits = %d must be <= 2 normal_dda_frac_bits = %d",
                 (int)d->norm_sq_frac_bits, 2 * (int)d->normal_dda_frac_bits);
        return -1;
    }
    if (d->power_lut_bits >= d->power_frac_bits) {
        snprintf(err, errlen, "design field power_lut_bits = %d must be < power_frac_bits = %d",
                 (int)d->power_lut_bits, (int)d->power_frac_bits);
        return -1;
    }
    if (d->normal_dda_int_bits + d->normal_dda_frac_bits + ci + d->subpixel_bits + 4 > 62) {
        snprintf(err, errlen,
                 "design fields normal_dda_int_bits + normal_dda_frac_bits + coord_int_bits + subpixel_bits = %d "
                 "exceed 58: the prestep product would not fit the 62-bit datapath",
                 (int)(d->normal_dda_int_bits + d->normal_dda_frac_bits + ci + d->subpixel_bits));
        return -1;
    }
    /* with auto, spanfx_stream_check_depth asks the same once the stream needs the unit */
    if (d->depth_test == 1 && (spanfx_depth_bits(d) > d->dda_frac_bits || spanfx_depth_bits(d) > d->normal_dda_frac_bits)) {
        snprintf(err, errlen, "design field depth_bits = %d must be <= dda_frac_bits = %d and normal_dda_frac_bits = %d "
                 "(z rides in the attribute accumulators)", spanfx_depth_bits(d), (int)d->dda_frac_bits,
                 (int)d->normal_dda_frac_bits);
        return -1;
    }
    if (d->interp == SPANFX_INTERP_PERSPECTIVE &&
        (d->persp_frac_bits > d->dda_frac_bits || d->persp_frac_bits > d->normal_dda_frac_bits)) {
        snprintf(err, errlen, "design field persp_frac_bits = %d must be <= dda_frac_bits = %d and normal_dda_frac_bits = %d "
                 "(1/w rides in the attribute accumulators)", (int)d->persp_frac_bits, (int)d->dda_frac_bits,
                 (int)d->normal_dda_frac_bits);
        return -1;
    }
    if (d->persp_recip_seed_bits > d->persp_recip_frac_bits) {
        snprintf(err, errlen, "design field persp_recip_seed_bits = %d must be <= persp_recip_frac_bits = %d",
                 (int)d->persp_recip_seed_bits, (int)d->persp_recip_frac_bits);
        return -1;
    }
    /* The prestep product (gradient x offset in half-subpixel units, two terms summed) must
     * stay inside the 63-bit signed container: see setup.h. */
    int prod_bits = d->dda_int_bits + d->dda_frac_bits + ci + d->subpixel_bits + 4;
    if (prod_bits > 62) {
        snprintf(err, errlen,
                 "design fields dda_int_bits + dda_frac_bits + coord_int_bits + subpixel_bits = %d exceed 58: "
                 "the prestep product would not fit the 62-bit datapath",
                 prod_bits - 4);
        return -1;
    }
    return 0;
}
