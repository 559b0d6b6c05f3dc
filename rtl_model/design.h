/* design.h: the design point, every width, method and rounding choice of the modelled chip.
 *
 * One plain struct passed by pointer; the model keeps no other configuration and no global
 * state. Field names carry the format they set. design.c holds the table of fields (name,
 * range, meaning) from which validation, the harness's design files and the report of the
 * resolved design point are all derived, so a field is described in exactly one place.
 *
 * Bit budget of the attribute path (the defaults follow it):
 *   A span of L pixels accumulates at most L * e_step of drift, where e_step = 2^-(f+1) is the
 *   rounding error of the gradient register with f = dda_frac_bits (round to nearest). To keep
 *   drift under a quarter of an output LSB of an n-bit output across the longest span the
 *   screen allows (2^(coord_int_bits-1) pixels), f >= coord_int_bits + n. The default
 *   (coord 14 bits, 8-bit output) needs 22 and gets 24. Below that, long spans on wide screens
 *   show drift first at their right end; the prestep keeps the start exact to half an LSB.
 */
#ifndef SPANFX_DESIGN_H
#define SPANFX_DESIGN_H

#include <stddef.h>
#include <stdint.h>

#include "fixed.h"

typedef enum spanfx_recip_method { SPANFX_RECIP_EXACT = 0, SPANFX_RECIP_NR = 1 } spanfx_recip_method;
typedef enum spanfx_interp_mode { SPANFX_INTERP_AFFINE = 0, SPANFX_INTERP_PERSPECTIVE = 1 } spanfx_interp_mode;
typedef enum spanfx_persp_method {
    SPANFX_PERSP_EXACT = 0,
    SPANFX_PERSP_RECIP = 1,
    SPANFX_PERSP_SUBDIVIDE = 2
} spanfx_persp_method;

typedef struct spanfx_design {
    /* frame */
    int32_t width;             /* pixels, 1..8192 and at most 2^(coord_int_bits-1) */
    int32_t height;            /* pixels, 1..8192 and at most 2^(coord_int_bits-1) */
    /* screen positions: sQ(coord_int_bits).(subpixel_bits); read through spanfx_coord_int_bits */
    int32_t coord_int_bits;    /* 8..15, or 0 (auto): the least that the resolution allows */
    int32_t subpixel_bits;     /* 0..8 */
    int32_t pos_round;         /* fx_round, host float -> position code */
    int32_t prestep;           /* 1: start values stepped to the first pixel centre */
    /* vertex and flat colours at the engine boundary: uQ(color_int_bits).(color_frac_bits) */
    int32_t color_int_bits;    /* 0..2 */
    int32_t color_frac_bits;   /* 4..16 */
    int32_t color_round;       /* fx_round, host float -> boundary code */
    /* reciprocal unit of setup: 1/area as uQ1.(recip_frac_bits) mantissa and a shift */
    int32_t recip_method;      /* spanfx_recip_method */
    int32_t recip_frac_bits;   /* 8..28 */
    int32_t recip_seed_bits;   /* 2..10, table seed index bits (method nr) */
    int32_t recip_iterations;  /* 0..4, Newton-Raphson steps (method nr) */
    /* gradients and span DDA accumulators: sQ(dda_int_bits).(dda_frac_bits), wrap-around */
    int32_t dda_int_bits;      /* 1..8 */
    int32_t dda_frac_bits;     /* color_frac_bits..32 */
    int32_t grad_round;        /* fx_round, gradient and prestep products */
    /* output quantiser: uQ0.(out_bits) unorm codes 0..2^out_bits-1 */
    int32_t out_bits;          /* 8, 10, 12 or 16 */
    int32_t out_round;         /* fx_round */
    /* Phong path: vertex normals at the boundary sQ1.(normal_frac_bits), interpolated in
     * sQ(normal_dda_int_bits).(normal_dda_frac_bits) */
    int32_t normal_frac_bits;      /* 4..16 */
    int32_t normal_dda_int_bits;   /* 1..8 */
    int32_t normal_dda_frac_bits;  /* 8..28, >= normal_frac_bits */
    /* normaliser (normalise.h) */
    int32_t norm_method;           /* spanfx_norm_method */
    int32_t norm_sq_frac_bits;     /* 8..24, even: N.N as uQ2.f */
    int32_t norm_frac_bits;        /* 8..24: 1/sqrt mantissa uQ1.f */
    int32_t norm_lut_bits;         /* 2..12 */
    int32_t norm_nr_iterations;    /* 0..3 */
    int32_t norm_round;            /* fx_round of the scaled normal */
    int32_t norm_pipelined;        /* 1: a pixel per clock; 0: one shared multiplier */
    int32_t unit_frac_bits;        /* 6..16: normalised normal, light and half vectors sQ1.f */
    /* shader (shader.h) and specular power unit (power.h) */
    int32_t shade_model;           /* 0 Blinn (N.H)^n, 1 Phong (R.V)^n */
    int32_t power_method;          /* spanfx_power_method */
    int32_t power_frac_bits;       /* 8..16: x and x^n as uQ1.f */
    int32_t power_lut_bits;        /* 2..12, < power_frac_bits */
    int32_t power_pipelined;
    int32_t shade_frac_bits;       /* 8..20: shader colour sum sQ2.f */
    int32_t shade_round;           /* fx_round of the shader's narrowings */
    /* cycle model (see cycles.h) */
    double clock_mhz;          /* 1..10000 */
    int32_t pixels_per_clock;  /* 1, 2, 4, 8 or 16 span DDA lanes */
    int32_t setup_cycles;      /* 1..64, fixed setup latency: vertex sort, deltas, area */
    int32_t scanline_cycles;   /* 1..16, edge walker cycles per scanline */
    int32_t setup_overlap;     /* 1: setup of the next primitive overlaps the current raster */
    /* depth unit (depth.h): z interpolated as one more attribute channel, z-buffer uQ0.depth_bits */
    int32_t depth_test;        /* spanfx_depth_mode (presence.h): off, on, or auto (when primitives overlap) */
    int32_t depth_bits;        /* 8..24, <= the accumulators' fraction bits, or 0 (auto): read through spanfx_depth_bits */
    int32_t depth_func;        /* 0 less, 1 lequal, 2 greater, 3 gequal, 4 always */
    /* units kept in the chip although the stream does not need them, to compare against the
     * chip that leaves them out (area.h); they change cost, never an image */
    int32_t force_normalise;   /* 1: normaliser and shader present without Phong primitives */
    int32_t force_power;       /* 1: power unit present without a specular material */
    int32_t force_rgb;         /* 1: three colour channels for a grey stream */
    /* attribute interpolation (persp.h): affine in screen space, or perspective-correct: a/w
     * and 1/w through the span DDA and a per-pixel division */
    int32_t interp;                  /* spanfx_interp_mode */
    int32_t persp_method;            /* spanfx_persp_method */
    int32_t persp_frac_bits;         /* 8..24: vertex 1/w at the boundary, uQ1.f, normalised per primitive */
    int32_t persp_span;              /* 2..64, a power of two: pixels between exact divisions (subdivide) */
    int32_t persp_recip_frac_bits;   /* 8..28: the divider's reciprocal mantissa uQ1.f (recip) */
    int32_t persp_recip_seed_bits;   /* 2..10: its seed table index bits (recip) */
    int32_t persp_recip_iterations;  /* 0..4: its Newton-Raphson steps (recip) */
} spanfx_design;

/* SPANFX_FIELD_AUTO: an integer in [min, max], or 0 for "auto", a value the model derives from the
 * rest of the design point (design files spell it "auto"). */
typedef enum spanfx_field_kind {
    SPANFX_FIELD_INT = 0,
    SPANFX_FIELD_BOOL = 1,
    SPANFX_FIELD_ENUM = 2,
    SPANFX_FIELD_REAL = 3,
    SPANFX_FIELD_AUTO = 4
} spanfx_field_kind;

typedef struct spanfx_field {
    const char *name;
    spanfx_field_kind kind;
    size_t offset;
    double min, max;           /* inclusive range of the value (enum: of the index) */
    const char *choices;       /* enum: comma-separated names in index order; int: allowed values or NULL */
    const char *doc;
} spanfx_field;

/* The field table; *count receives its length. Static, read-only. */
const spanfx_field *spanfx_design_fields(int *count);

void spanfx_design_set_default(spanfx_design *d);

/* The integer bits of screen positions: coord_int_bits, or with 0 (auto) the least that holds
 * the screen and a guard band as wide again beyond its far edges (the check below):
 * ceil(log2(max(width, height))) + 1, at least 8. Narrower positions shorten the coordinate
 * registers, the edge dividers and their cycles (cycles.h); the geometry stage culls at the
 * edge of this range (pyharness/geometry.py), so a smaller screen has a narrower guard band. */
int spanfx_coord_int_bits(const spanfx_design *d);

/* The z-buffer bits: depth_bits, or with 0 (auto) as many as the accumulators that carry z hold:
 * min(dda_frac_bits, normal_dda_frac_bits, 24). */
int spanfx_depth_bits(const spanfx_design *d);

/* Checks every field's range and the combinations the datapath needs. Returns 0, or -1 with a
 * message naming the field and its allowed range in err (caller-owned, errlen bytes). */
int spanfx_design_check(const spanfx_design *d, char *err, size_t errlen);

#endif
