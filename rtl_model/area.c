/* area.c: the hardware of each unit and its area (contract and formulas in area.h). */
#include "area.h"

#include "fixed.h"
#include "normalise.h"
#include "power.h"
#include "recip.h"

typedef struct part_list {
    spanfx_part *p;
    int n;
} part_list;

static void add(part_list *l, int unit, int kind, int count, int a, int b, const char *what)
{
    if (count <= 0 || l->n >= SPANFX_MAX_PARTS) return;
    spanfx_part *q = &l->p[l->n++];
    q->unit = unit;
    q->kind = kind;
    q->count = count;
    q->a = a;
    q->b = b;
    q->what = what;
}

static int popcount(int n)
{
    int c = 0;
    for (; n > 0; n >>= 1) c += n & 1;
    return c;
}

const char *spanfx_unit_omitted(int unit, const spanfx_presence *p)
{
    switch (unit) {
    case SPANFX_UNIT_INPUT: return "host side of the boundary, not a chip unit";
    case SPANFX_UNIT_RECIP: return p->interpolated ? NULL : "only flat primitives: no gradients to divide";
    case SPANFX_UNIT_NORMALISE:
    case SPANFX_UNIT_SHADER: return p->phong ? NULL : "no Phong primitives";
    case SPANFX_UNIT_POWER:
        if (!p->phong) return "no Phong primitives";
        return p->specular ? NULL : "no material with a specular colour";
    case SPANFX_UNIT_PERSP:
        if (p->persp) return NULL;
        return p->interpolated ? "interp affine: attributes interpolated in screen space"
                               : "only flat primitives: no attribute to divide";
    case SPANFX_UNIT_DEPTH:
        if (p->depth) return NULL;
        return p->overlap == 0 ? "depth_test auto: no two primitives cover a common pixel"
                               : "depth_test off: visibility by stream (painter's) order";
    default: return NULL;
    }
}

int spanfx_area_parts(const spanfx_design *d, const spanfx_presence *p, spanfx_part *parts)
{
    part_list l = {parts, 0};
    const int ci = spanfx_coord_int_bits(d), sp = d->subpixel_bits;
    const int wc = 1 + ci + sp + 1; /* doubled positions */
    const int wcol = 1 + d->dda_int_bits + d->dda_frac_bits;
    const int wnrm = 1 + d->normal_dda_int_bits + d->normal_dda_frac_bits;
    /* channels the accumulators must hold: colours always (one for a grey stream); normals and
     * light vectors for Phong */
    const int nch_col = p->color_channels, nch_nrm = p->phong ? 3 + 6 * p->interp_lights : 0;
    const int lanes = d->pixels_per_clock;
    const int cw = d->color_int_bits + d->color_frac_bits, nw = 2 + d->normal_frac_bits;
    const int aw = p->phong && nw > cw + 1 ? nw : cw + 1; /* attribute difference width */

    /* setup */
    add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_REGISTER, 3, 2 * wc + aw * (nch_col + nch_nrm), 0, "vertex registers");
    add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_COMPARATOR, 3, wc, 0, "vertex sort by y");
    add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_ADDER, 6, wc + 1, 0, "edge deltas");
    add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_MULTIPLIER, 2, wc + 1, wc + 1, "doubled area (cross product)");
    add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_DIVIDER, 3, ci + 2, 2 * wc + 2, "edge dividers (start and step quotients)");
    if (p->interpolated) {
        add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_MULTIPLIER, 2, aw + 1, wc + 1, "gradient numerators");
        add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_MULTIPLIER, 1, aw + wc + 2, d->recip_frac_bits + 1,
            "gradient = numerator x reciprocal");
        add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_MULTIPLIER, 1, wcol > wnrm ? wcol : wnrm, wc + 1, "prestep product");
        add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_REGISTER, 1, 3 * (nch_col * wcol + nch_nrm * wnrm), 0,
            "plane origin and gradients");
    }
    if (p->persp) {
        /* each vertex's 1/w, the product a q per vertex and channel on one multiplier, and the
         * 1/w channel's plane */
        const int qw = d->persp_frac_bits + 1, wq = p->phong && wnrm > wcol ? wnrm : wcol;
        add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_REGISTER, 3, qw, 0, "vertex 1/w");
        add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_MULTIPLIER, 1, aw, qw, "a q premultiply (shared)");
        add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_REGISTER, 1, 3 * wq, 0, "1/w plane origin and gradients");
    }
    /* edge walk: two active edges, each column and remainder; the left edge carries the start values */
    add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_ADDER, 2, ci + 3, 0, "edge columns");
    add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_ADDER, 2, 2 * wc + 2, 0, "edge remainders");
    add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_REGISTER, 2, ci + 3 + 2 * wc + 2, 0, "edge registers");
    add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_ADDER, nch_col, wcol, 0, "left-edge colour steps");
    add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_ADDER, nch_nrm, wnrm, 0, "left-edge normal and light steps");
    add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_REGISTER, 1, nch_col * wcol * 3 + nch_nrm * wnrm * 3, 0,
        "start values and the two steps per channel");
    if (p->persp) {
        const int wq = p->phong && wnrm > wcol ? wnrm : wcol;
        add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_ADDER, 1, wq, 0, "left-edge 1/w step");
        add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_REGISTER, 1, 3 * wq, 0, "1/w start value and steps");
    }
    /* The units below have RTL (rtl_model/verilog/); their parts follow the modules, part by
     * part, and pyharness/synth.py checks the sums against Yosys (docs/rtl.md). */
    const int W = p->phong && wnrm > wcol ? wnrm : wcol; /* the span DDA's register width, as the RTL's */
    /* reciprocal (spanfx_recip): a of the doubled area's width */
    if (p->interpolated) {
        const int rf = d->recip_frac_bits, awr = 2 * wc + 2 < 62 ? 2 * wc + 2 : 62;
        add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_REGISTER, 1, rf + 25, 0, "state, count, mantissa and shift out");
        add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_COMPARATOR, 1, awr, 0, "leading-one detector");
        if (d->recip_method == SPANFX_RECIP_EXACT) {
            add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_REGISTER, 1, 2 * awr + rf + 3, 0, "divisor, remainder, quotient");
            add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_ADDER, 4, awr + 1, 0, "remainder compare and subtract (step and first bit)");
            add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_SHIFTER, 1, awr + 1, awr, "2^(n-1) for the first bit");
            add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_MUX, 2, awr + 1, 0, "remainder select");
            add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_ADDER, 1, rf + 1, 0, "rounding");
        } else {
            const int g = rf + 1, yw = rf + 4;
            add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_ROM, 1, (1 << d->recip_seed_bits) * (rf + 1), 0, "seed table");
            add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_SHIFTER, 1, g + 1, awr + g, "mantissa alignment");
            add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_REGISTER, 1, (g + 1) + yw + (g + yw + 1) + 1, 0, "m, y, product");
            if (d->recip_iterations > 0) {
                add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_MULTIPLIER, 1, yw, g + yw + 1, "Newton-Raphson: y (2 - m y)");
                add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_MULTIPLIER, 1, g + 1, yw, "Newton-Raphson: m y");
                add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_MUX, 1, 2 * (g + yw + 1), 0, "product select");
                add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_ADDER, 2, g + yw + 1, 0, "2 - m y and its clamp");
            }
            add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_RANGE_CHECK, 2, yw, 0, "result clamps");
        }
    }
    /* span DDA (spanfx_span_dda): one per channel; lane k adds k g to the beat's value (a constant
     * multiple: one adder per further bit of k), every lane wraps to the register width */
    {
        const int nch = (p->phong && nch_nrm > nch_col ? nch_nrm : nch_col) + (p->depth ? 1 : 0) + (p->persp ? 1 : 0);
        int cn = 1; /* the pixel count's bits */
        while ((1 << cn) <= d->width) cn++;
        cn += 1;
        int lane_adds = 0;
        for (int k = 1; k < lanes; k++) lane_adds += popcount(k);
        add(&l, SPANFX_UNIT_SPAN_DDA, SPANFX_PART_REGISTER, nch, (lanes > 1 ? 3 : 2) * W + cn + lanes + 9, 0,
            "accumulator, step, stride (lanes g: the step at one lane), count, width");
        add(&l, SPANFX_UNIT_SPAN_DDA, SPANFX_PART_ADDER, nch * (lane_adds + popcount(lanes)), W, 0,
            "accumulator and lane adders");
        add(&l, SPANFX_UNIT_SPAN_DDA, SPANFX_PART_SHIFTER, nch, W, W, "register-width mask");
        add(&l, SPANFX_UNIT_SPAN_DDA, SPANFX_PART_MUX, nch * (2 * lanes + 1), W, 0, "wrap per lane, start load");
        add(&l, SPANFX_UNIT_SPAN_DDA, SPANFX_PART_ADDER, 2 * nch, cn, 0, "pixels left");
        add(&l, SPANFX_UNIT_SPAN_DDA, SPANFX_PART_COMPARATOR, nch * (2 * lanes + 2), cn, 0, "lane valid and last");
    }
    if (p->persp) {
        /* perspective divider (persp.h): a = A / Q for every attribute channel, at the span
         * DDA's width W and fraction bits f */
        const int nd = p->phong && nch_nrm > nch_col ? nch_nrm : nch_col;
        const int f = p->phong && wnrm > wcol ? d->normal_dda_frac_bits : d->dda_frac_bits;
        if (d->persp_method == SPANFX_PERSP_EXACT) {
            /* pipelined: a row per quotient bit, a pixel a clock per lane */
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_ARRAY_DIVIDER, nd * lanes, W, W, "array dividers, a row a quotient bit");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_COMPARATOR, nd * lanes, W + (W - 1 - f), 0, "quotient of 2^di or more");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_REGISTER, nd * lanes, W * (W + 1), 0,
                "pipeline: partial remainder and quotient per row");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_INCREMENTER, nd * lanes, W, 0, "rounding to nearest even");
        } else if (d->persp_method == SPANFX_PERSP_RECIP) {
            const int rf = d->persp_recip_frac_bits, g = rf + 2;
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_ROM, 1, (1 << d->persp_recip_seed_bits) * (rf + 1), 0, "seed table");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_COMPARATOR, lanes, W, 0, "leading-one detector of Q");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_SHIFTER, lanes, g, W, "mantissa alignment");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_MULTIPLIER, 2 * d->persp_recip_iterations * lanes, g, g,
                "Newton-Raphson, pipelined: m y and y (2 - m y)");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_REGISTER, (1 + 2 * d->persp_recip_iterations) * lanes, 2 * g, 0,
                "pipeline registers");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_MULTIPLIER, nd * lanes, W, rf + 1, "a = A R");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_SHIFTER, nd * lanes, W, W + rf, "a's alignment and rounding");
        } else {
            int kb = 0;
            while ((1 << kb) < d->persp_span) kb++;
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_DIVIDER, nd, W, W, "exact points: restoring dividers");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_DIVIDER, nd, W + 1, kb + 1, "last segment's chord step d / m");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_REGISTER, nd, 2 * W + kb + 1, 0, "segment ends, remainder");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_ADDER, nd * lanes, W, 0, "chord value");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_ADDER, nd * lanes, kb + 2, 0, "chord remainder");
            add(&l, SPANFX_UNIT_PERSP, SPANFX_PART_COMPARATOR, 1, kb + 1, 0, "segment position");
        }
    }
    if (p->phong) {
        /* normaliser (spanfx_normalise): pipelined, one per vector and lane; iterative (no RTL),
         * one per lane with one multiplier */
        const int pipe = d->norm_pipelined, m = d->norm_method;
        const int vectors = pipe ? (1 + 2 * p->interp_lights) * lanes : lanes;
        const int vw = d->normal_dda_frac_bits + 2, qw = 2 * vw + 2, fs = d->norm_sq_frac_bits;
        const int fr = d->norm_frac_bits, uw = d->unit_frac_bits + 2, k = d->norm_lut_bits;
        const int wi = wnrm;
        if (m != SPANFX_NORM_NONE || pipe) {
            /* the front: clip, squares, N.N */
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_RANGE_CHECK, 6 * vectors, wi, 0, "component clips");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, pipe ? 3 * vectors : vectors, vw, vw, "N.N squares");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ADDER, 2 * vectors, qw, 0, "N.N sum");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_REGISTER, vectors, 3 * vw + fs + 5, 0, "front register");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_REGISTER, vectors, 3 * uw + 2, 0, "output register");
        }
        if (m == SPANFX_NORM_EXACT) {
            const int xa = 2 * vw + 2 * d->unit_frac_bits + 2, n3 = 3 * vectors;
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, pipe ? 3 * vectors : vectors, vw, vw, "|N|^2 again");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, n3, vw, vw, "component squares");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ARRAY_DIVIDER, n3, xa, xa, "n^2 / |N|^2");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ADDER, n3 * 2 * (xa / 2), xa, 0,
                "square root, a digit per row: compare and subtract");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MUX, n3 * (xa / 2), xa, 0, "square root: remainder select");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, n3, xa / 2 + 2, xa / 2 + 2, "rounding: (2q + 1)^2");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, n3, xa + 4, xa, "rounding: times |N|^2");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_COMPARATOR, 2 * n3, 2 * xa + 4, 0, "rounding compare");
        } else if (pipe) {
            const int lr = m == SPANFX_NORM_LUT_NR ? 1 + d->norm_nr_iterations : 1;
            const int xw = fr + 4, sw = 2 * xw + 2, g = fr + 2, yw = fr + 3;
            const int rw = fr + 3, pw = vw + rw + 2, n3 = 3 * vectors;
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_REGISTER, vectors, lr * (3 * vw + 3) + fr + 8, 0,
                "vector delay and 1/sqrt register");
            if (m == SPANFX_NORM_TAYLOR1 || m == SPANFX_NORM_TAYLOR2)
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ADDER, 2 * vectors, xw, 0, "(3 - s) / 2, s - 1");
            if (m == SPANFX_NORM_TAYLOR2) {
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, vectors, xw, xw, "(s-1)^2");
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ADDER, 3 * vectors, sw, 0, "series sum");
            }
            if (m >= SPANFX_NORM_LUT) {
                const int entries = 3 * (1 << (k - 2)) + (m == SPANFX_NORM_LUT_LERP);
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_COMPARATOR, vectors, fs + 2, 0, "even leading-zero count");
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_SHIFTER, vectors, fs + k + 2, fs + 2, "table index");
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ROM, vectors * (m == SPANFX_NORM_LUT_LERP ? 2 : 1),
                    entries * (fr + 2), 0, "1/sqrt table (a read port per vector)");
            }
            if (m == SPANFX_NORM_LUT_LERP) {
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, vectors, fr + 3, fs + 2, "interpolation");
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ADDER, 2 * vectors, fr + fs + 5, 0, "interpolation sums");
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_SHIFTER, 2 * vectors, fr + fs + 5, fs + 2, "fraction shifts");
            }
            if (m == SPANFX_NORM_LUT_NR) {
                const int it = d->norm_nr_iterations;
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_SHIFTER, vectors, fs + g + 2, fs + 2, "m for the steps");
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_REGISTER, vectors, g + it * (yw + g + 5), 0, "step registers");
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, it * vectors, yw, yw, "Newton-Raphson: y^2");
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, it * vectors, g, fr + 6, "Newton-Raphson: m y^2");
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, it * vectors, yw, fr + 4, "Newton-Raphson: y (3 - m y^2)");
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ADDER, 2 * it * vectors, fr + 4, 0, "3 - m y^2 and its clamp");
            }
            /* the scaling: N times 1/sqrt (none: times one, no multiplier), rounded by a shift
             * that varies with the table's exponent (the series methods': fixed), clamped */
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, m == SPANFX_NORM_NONE ? 0 : n3, vw, rw,
                "scaling N by 1/sqrt");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ADDER, n3, pw, 0, "rounding bias");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_SHIFTER, m >= SPANFX_NORM_LUT ? n3 : 0, pw, 32, "scaling shift");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_RANGE_CHECK, 2 * n3, pw, 0, "output clamps");
        } else if (m != SPANFX_NORM_NONE) {
            /* iterative: one multiplier and the method's table, a pass per product */
            const int entries = 3 * (1 << (k - 2)) + (m == SPANFX_NORM_LUT_LERP);
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, vectors, vw, fr + 3, "shared multiplier");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ADDER, 2 * vectors, qw, 0, "accumulator");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_REGISTER, vectors, 3 * vw + qw + fr + 3, 0, "operand registers");
            if (m >= SPANFX_NORM_LUT) add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ROM, 1, entries * (fr + 2), 0, "1/sqrt table");
        }
        /* shader (spanfx_shader): per light N.L and N.H (or R.V), clamps; per channel the colour sum */
        const int fu = d->unit_frac_bits, uwu = fu + 2, dw = 3 * uwu + 4, rwv = 4 * uwu + 8;
        const int pf = d->power_frac_bits, nl = p->n_lights > 0 ? p->n_lights : 1;
        const int sumw = cw + pf + 8, ow = d->shade_frac_bits + 3, blinn = d->shade_model == 0;
        const int spec = p->specular, pm = d->power_method;
        int nb = 1;
        while ((1 << nb) <= p->max_shininess) nb++;
        const int lp = !spec ? 0 : pm == SPANFX_POW_EXACT ? nb + 1 : pm == SPANFX_POW_SQUARING ? nb
                              : pm == SPANFX_POW_LUT ? 1 : 2;
        /* a grey chip computes one colour channel and drives it onto all three (COLS = 1) */
        const int cols = p->color_channels == 1 ? 1 : 3;
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_RAM, lanes, cols * (1 + 2 * nl) * cw + 6 * nl * uwu + nb, 0,
            "material (the channels computed) and light registers");
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_MULTIPLIER, (blinn ? 6 : 3) * nl * lanes, uwu, uwu, "N.L and N.H");
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_ADDER, (blinn ? 4 : 2) * nl * lanes, dw, 0, "dot product sums");
        if (!blinn) {
            add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_MULTIPLIER, nl * lanes, dw, uwu, "R.V = 2 (N.L) N_z - L_z");
            add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_ADDER, nl * lanes, rwv, 0, "R.V sum");
        }
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_ADDER, 2 * nl * lanes, blinn ? dw : rwv, 0, "clamp roundings");
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_RANGE_CHECK, 4 * nl * lanes, blinn ? dw : rwv, 0, "clamps to [0, 1]");
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_REGISTER, lanes, (lp + 1) * (nl * (pf + 2) + 16) + cols * ow + lp + 2, 0,
            "clamped dot products along the power unit, colour out");
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_MULTIPLIER, cols * nl * (1 + spec) * lanes, cw, pf + 1,
            "diffuse and specular colours");
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_ADDER, cols * (nl * (1 + spec) + 1) * lanes, sumw, 0, "colour sums, rounding");
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_RANGE_CHECK, 2 * cols * lanes, sumw, 0, "colour clamps");
        if (spec) {
            /* power unit (spanfx_power): one per light and lane; iterative (no RTL): one multiplier */
            const int units = nl * lanes, ppipe = d->power_pipelined, f1 = pf + 1, kk = d->power_lut_bits;
            const int entries = (1 << kk) + 1;
            if (pm == SPANFX_POW_EXACT || pm == SPANFX_POW_SQUARING) {
                /* square-and-multiply, a stage per exponent bit: the first stage's product is by
                 * one and the last stage's square unused (none built); the first square is of
                 * x itself, F + 1 bits wide */
                const int g1 = pm == SPANFX_POW_EXACT ? 63 : f1;
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_MULTIPLIER, ppipe ? (2 * nb - 3) * units : units, g1, g1,
                    pm == SPANFX_POW_EXACT ? "square-and-multiply on 62-bit fractions (exact)" : "squarings");
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_MULTIPLIER, ppipe && nb > 1 ? units : 0, f1, f1, "x^2");
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_REGISTER, ppipe ? nb * units : units, 2 * g1 + nb, 0, "chain stages");
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_MUX, 2 * (ppipe ? nb : 1) * units, g1, 0, "take or pass");
            }
            if (pm == SPANFX_POW_LUT || pm == SPANFX_POW_LUT_LERP) {
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_RAM, units, entries * f1, 0, "x^n table, loaded per material");
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_MUX, pm == SPANFX_POW_LUT_LERP ? units * entries : 0, f1, 0,
                    "second read port");
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_ADDER, units, f1, 0, "index");
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_REGISTER, units, pm == SPANFX_POW_LUT_LERP ? 4 * f1 + 1 : f1, 0,
                    "read and result registers");
            }
            if (pm == SPANFX_POW_LUT_LERP) {
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_MULTIPLIER, units, f1, pf - kk > 0 ? pf - kk : 1, "interpolation");
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_ADDER, 2 * units, f1, 0, "difference and sum");
            }
            if (pm == SPANFX_POW_SCHLICK) {
                const int dwp = pf + nb + 2, qwp = dwp + pf + 2;
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_MULTIPLIER, units, nb, dwp, "n (1 - x)");
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_ADDER, 3 * units, qwp, 0, "denominator and numerator");
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_REGISTER, units, 2 * qwp + f1 + 1, 0, "quotient operands, result");
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_ARRAY_DIVIDER, ppipe ? units : 0, f1, qwp, "x / (n - n x + x)");
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_DIVIDER, ppipe ? 0 : units, f1, qwp, "x / (n - n x + x), a bit per cycle");
            }
        }
    }
    /* depth unit (spanfx_depth): z rounded from its accumulator, clamped, compared; the z-buffer
     * memory is external, like the framebuffer, and not counted; z's accumulator is a span DDA
     * channel */
    if (p->depth) {
        const int tw = W + 2, db = spanfx_depth_bits(d);
        /* z's shift to the buffer's B bits is fixed per primitive kind (Gouraud RF - B, Phong
         * RF_PHONG - B): a mux when the two differ, a rounding only when one is positive, and
         * then an increment and a compare of the few bits shifted out */
        const int sh0 = d->dda_frac_bits - db, sh1 = d->normal_dda_frac_bits - db;
        const int shmax = sh0 > sh1 ? sh0 : sh1;
        add(&l, SPANFX_UNIT_DEPTH, SPANFX_PART_MUX, sh0 != sh1 ? lanes : 0, tw, 0, "shift by primitive kind");
        add(&l, SPANFX_UNIT_DEPTH, SPANFX_PART_INCREMENTER, shmax > 0 ? lanes : 0, tw - (sh0 < sh1 ? sh0 : sh1), 0,
            "rounding increment");
        add(&l, SPANFX_UNIT_DEPTH, SPANFX_PART_COMPARATOR, shmax > 0 ? lanes : 0, shmax, 0, "remainder against a half");
        add(&l, SPANFX_UNIT_DEPTH, SPANFX_PART_RANGE_CHECK, 2 * lanes, tw, 0, "clamp to [0, 2^B - 1]");
        add(&l, SPANFX_UNIT_DEPTH, SPANFX_PART_COMPARATOR, lanes, db + 2, 0, "depth compare");
        add(&l, SPANFX_UNIT_DEPTH, SPANFX_PART_REGISTER, lanes, db + 3, 0, "z out, pass");
        add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_MULTIPLIER, 1, aw + 1 > db + 1 ? aw + 1 : db + 1, wc + 1,
            "z gradient numerators (shared)");
    }
    /* output quantiser (spanfx_quant): v (2^n - 1) as a shift and a subtract, rounding add,
     * clamp; per channel and lane (a grey chip drives one code onto all three channels) */
    {
        const int win = p->phong ? d->shade_frac_bits + 3 : W, tw = win + d->out_bits + 2;
        const int fq = p->phong ? d->shade_frac_bits : d->dda_frac_bits;
        const int up = d->out_round != FX_TRUNC;
        /* v 2^n - v: a subtractor as wide as v, its top n + 2 bits from v's sign alone */
        add(&l, SPANFX_UNIT_OUTPUT, SPANFX_PART_ADDER, nch_col * lanes, win, 0, "v (2^n - 1)");
        /* half up: a half added at the code's last fraction bit, an increment above it; the
         * clamps see the integer part only */
        add(&l, SPANFX_UNIT_OUTPUT, SPANFX_PART_INCREMENTER, up ? nch_col * lanes : 0, tw - fq + 1, 0, "rounding");
        add(&l, SPANFX_UNIT_OUTPUT, SPANFX_PART_RANGE_CHECK, nch_col * lanes * 2, tw - fq, 0, "clamp to [0, 2^n - 1]");
        add(&l, SPANFX_UNIT_OUTPUT, SPANFX_PART_REGISTER, nch_col * lanes, d->out_bits + 2, 0, "output code");
    }
    return l.n;
}

static int bits_of(int n) /* ceil(log2 n): the stages of a shifter over n positions */
{
    int k = 0;
    while ((1 << k) < n) k++;
    return k;
}

/* {arrays, rest} per unit, fitted to Yosys over the calibration points (area.h); the order of
 * spanfx_unit */
static const double UNIT_SCALE[SPANFX_UNIT_COUNT][2] = {
#include "area_scale.inc"
};

void spanfx_unit_scale(int unit, double scale[2])
{
    scale[0] = scale[1] = 1.0;
    if (unit >= 0 && unit < SPANFX_UNIT_COUNT && UNIT_SCALE[unit][0] > 0.0) {
        scale[0] = UNIT_SCALE[unit][0];
        scale[1] = UNIT_SCALE[unit][1];
    }
}

double spanfx_component_ge(const spanfx_part *q)
{
    const double n = q->count, a = q->a, b = q->b;
    switch (q->kind) {
    case SPANFX_PART_ADDER: return n * SPANFX_GE_ADDER * a;
    case SPANFX_PART_INCREMENTER: return n * SPANFX_GE_INCREMENTER * a;
    case SPANFX_PART_COMPARATOR: return n * SPANFX_GE_COMPARATOR * a;
    case SPANFX_PART_REGISTER: return n * SPANFX_GE_REGISTER * a;
    case SPANFX_PART_MUX: return n * SPANFX_GE_MUX * a;
    case SPANFX_PART_MULTIPLIER: return n * SPANFX_GE_MULTIPLIER * a * b;
    case SPANFX_PART_DIVIDER: return n * (SPANFX_GE_ADDER * b + SPANFX_GE_REGISTER * (a + b));
    case SPANFX_PART_ROM: return n * SPANFX_GE_ROM * a;
    case SPANFX_PART_RAM: return n * SPANFX_GE_RAM * a;
    case SPANFX_PART_SHIFTER: return n * SPANFX_GE_SHIFTER * a * bits_of(q->b);
    case SPANFX_PART_ARRAY_DIVIDER: return n * SPANFX_GE_ARRAY_DIVIDER * a * b;
    case SPANFX_PART_RANGE_CHECK: return n * SPANFX_GE_RANGE_CHECK * a;
    default: return 0.0;
    }
}

int spanfx_part_is_array(int kind)
{
    return kind == SPANFX_PART_MULTIPLIER || kind == SPANFX_PART_ARRAY_DIVIDER || kind == SPANFX_PART_SHIFTER;
}

double spanfx_part_ge(const spanfx_part *q)
{
    double scale[2];
    spanfx_unit_scale(q->unit, scale);
    return spanfx_component_ge(q) * scale[spanfx_part_is_array(q->kind) ? 0 : 1];
}

double spanfx_area(const spanfx_design *d, const spanfx_presence *p, double by_unit[SPANFX_UNIT_COUNT])
{
    spanfx_part parts[SPANFX_MAX_PARTS];
    int n = spanfx_area_parts(d, p, parts);
    double total = 0.0;
    for (int u = 0; u < SPANFX_UNIT_COUNT; u++) by_unit[u] = 0.0;
    for (int k = 0; k < n; k++) {
        double ge = spanfx_part_ge(&parts[k]);
        by_unit[parts[k].unit] += ge;
        total += ge;
    }
    return total;
}
