/* area.c: the hardware of each unit and its area (contract and formulas in area.h). */
#include "area.h"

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

static int log2_ceil(int n)
{
    int k = 0;
    while ((1 << k) < n) k++;
    return k;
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
    /* reciprocal */
    if (p->interpolated) {
        const int rf = d->recip_frac_bits;
        if (d->recip_method == SPANFX_RECIP_EXACT) {
            add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_DIVIDER, 1, rf + 2, 2 * wc + 2, "restoring divider, a bit per cycle");
        } else {
            add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_ROM, 1, (1 << d->recip_seed_bits) * (rf + 1), 0, "seed table");
            add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_MULTIPLIER, d->recip_iterations > 0 ? 1 : 0, rf + 2, rf + 2,
                "Newton-Raphson multiplier (shared by both products)");
            add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_ADDER, d->recip_iterations > 0 ? 1 : 0, rf + 3, 0, "2 - m y");
        }
        add(&l, SPANFX_UNIT_RECIP, SPANFX_PART_COMPARATOR, 1, 2 * wc + 2, 0, "leading-one detector");
    }
    /* edge walk: two active edges, each column and remainder; the left edge carries the start values */
    add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_ADDER, 2, ci + 3, 0, "edge columns");
    add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_ADDER, 2, 2 * wc + 2, 0, "edge remainders");
    add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_REGISTER, 2, ci + 3 + 2 * wc + 2, 0, "edge registers");
    add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_ADDER, nch_col, wcol, 0, "left-edge colour steps");
    add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_ADDER, nch_nrm, wnrm, 0, "left-edge normal and light steps");
    add(&l, SPANFX_UNIT_EDGE_WALK, SPANFX_PART_REGISTER, 1, nch_col * wcol * 3 + nch_nrm * wnrm * 3, 0,
        "start values and the two steps per channel");
    /* span DDA: one adder per channel and lane; lane k starts at c + k g (shift-add, counted as adders) */
    add(&l, SPANFX_UNIT_SPAN_DDA, SPANFX_PART_ADDER, nch_col * lanes + nch_col * (lanes - 1), wcol, 0, "colour adders");
    add(&l, SPANFX_UNIT_SPAN_DDA, SPANFX_PART_REGISTER, nch_col * lanes, wcol, 0, "colour accumulators");
    add(&l, SPANFX_UNIT_SPAN_DDA, SPANFX_PART_ADDER, nch_nrm * lanes + nch_nrm * (lanes - 1), wnrm, 0,
        "normal and light vector adders");
    add(&l, SPANFX_UNIT_SPAN_DDA, SPANFX_PART_REGISTER, nch_nrm * lanes, wnrm, 0, "normal and light accumulators");
    if (p->phong) {
        /* normaliser: pipelined, one per vector and lane; iterative, one per lane with one multiplier */
        const int vectors = d->norm_pipelined ? (1 + 2 * p->interp_lights) * lanes : lanes;
        const int fn = d->normal_dda_frac_bits + 2, fr = d->norm_frac_bits + 1, fs = d->norm_sq_frac_bits + 2;
        const int pipe = d->norm_pipelined;
        const int m = d->norm_method;
        if (m != 1) { /* none: no unit */
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, pipe ? 3 * vectors : vectors, fn, fn, "N.N squares");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ADDER, 2 * vectors, 2 * fn, 0, "N.N sum");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, pipe ? 3 * vectors : 0, fn, fr, "scaling N by r");
            add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_REGISTER, vectors, 3 * fn + fs + fr, 0, "pipeline registers");
            const int entries = 3 * (1 << (d->norm_lut_bits - 2)) + (m == 5);
            /* exact: a digit-recurrence square root and divide; pipelined, one stage per result bit */
            if (m == 0) add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_DIVIDER,
                            2 * vectors * (pipe ? d->unit_frac_bits + 2 : 1), d->unit_frac_bits + 2, 2 * fn,
                            "square root and divide (exact)");
            if (m == 2 || m == 3) add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ADDER, vectors, fr + 1, 0, "series sum");
            if (m == 3) add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, pipe ? vectors : 0, fr, fr, "(s-1)^2");
            if (m >= 4) {
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_ROM, 1, entries * fr, 0, "1/sqrt table (shared by the vectors)");
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_COMPARATOR, vectors, fs, 0, "even leading-zero count");
            }
            if (m == 5) add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, pipe ? vectors : 0, fr, fs, "interpolation");
            if (m == 6)
                add(&l, SPANFX_UNIT_NORMALISE, SPANFX_PART_MULTIPLIER, pipe ? 3 * d->norm_nr_iterations * vectors : 0,
                    fr + 1, fr + 1, "Newton-Raphson steps");
        }
        /* shader: per light two dot products; the colour sum multiply-adds per channel */
        const int fu = d->unit_frac_bits + 2, pf = d->power_frac_bits + 1;
        const int nl = p->n_lights > 0 ? p->n_lights : 1;
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_MULTIPLIER, 6 * nl * lanes, fu, fu, "N.L and N.H (or R.V)");
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_ADDER, 4 * nl * lanes, 2 * fu + 2, 0, "dot product sums");
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_MULTIPLIER, 2 * nch_col * nl * lanes, cw, pf,
            "diffuse and specular colours");
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_ADDER, nch_col * (2 * nl) * lanes, cw + pf + 2, 0, "colour sums");
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_REGISTER, nch_col * lanes, d->shade_frac_bits + 3, 0,
            "colour registers");
        add(&l, SPANFX_UNIT_SHADER, SPANFX_PART_RAM, 1, nch_col * (1 + 2 * nl) * cw + 12, 0, "material registers");
        if (p->specular) {
            const int k = d->power_lut_bits, pm = d->power_method;
            const int units = nl * lanes;
            int muls = log2_ceil(p->max_shininess + 1) * 2 - 1;
            if (muls < 1) muls = 1;
            if (pm == 0 || pm == 3)
                add(&l, SPANFX_UNIT_POWER, SPANFX_PART_MULTIPLIER, d->power_pipelined ? muls * units : units,
                    pm == 0 ? 62 : pf, pm == 0 ? 62 : pf, pm == 0 ? "wide square-and-multiply (exact)" : "squarings");
            if (pm == 1 || pm == 2) add(&l, SPANFX_UNIT_POWER, SPANFX_PART_RAM, 1, ((1 << k) + 1) * pf, 0,
                                        "x^n table, loaded per material");
            if (pm == 2) add(&l, SPANFX_UNIT_POWER, SPANFX_PART_MULTIPLIER, units, pf, pf - k, "interpolation");
            if (pm == 4) add(&l, SPANFX_UNIT_POWER, SPANFX_PART_DIVIDER, units * (d->power_pipelined ? pf + 1 : 1), pf + 1,
                             12 + pf, "x / (n - n x + x)");
            if (pm == 4) add(&l, SPANFX_UNIT_POWER, SPANFX_PART_MULTIPLIER, units, 12, pf, "n (1 - x)");
        }
    }
    /* depth unit: z as one more accumulator per lane, rounding, compare; the z-buffer memory is
     * external, like the framebuffer, and not counted */
    if (p->depth) {
        const int wz = p->phong ? wnrm : wcol;
        add(&l, SPANFX_UNIT_DEPTH, SPANFX_PART_ADDER, 2 * lanes, wz, 0, "z adder and rounding");
        add(&l, SPANFX_UNIT_DEPTH, SPANFX_PART_REGISTER, 2 * lanes, wz + spanfx_depth_bits(d), 0, "z and buffer word");
        add(&l, SPANFX_UNIT_DEPTH, SPANFX_PART_COMPARATOR, lanes, spanfx_depth_bits(d) + 1, 0, "depth compare");
        add(&l, SPANFX_UNIT_SETUP, SPANFX_PART_MULTIPLIER, 1, aw + 1 > spanfx_depth_bits(d) + 1 ? aw + 1 : spanfx_depth_bits(d) + 1,
            wc + 1, "z gradient numerators (shared)");
    }
    /* output quantiser: v (2^n - 1) as a shift and a subtract, rounding add, clamp; per channel and
     * lane (a grey chip drives one code onto all three framebuffer channels) */
    const int win = p->phong ? d->shade_frac_bits + 3 : wcol;
    add(&l, SPANFX_UNIT_OUTPUT, SPANFX_PART_ADDER, nch_col * lanes * 2, win + d->out_bits, 0, "scale and round");
    add(&l, SPANFX_UNIT_OUTPUT, SPANFX_PART_COMPARATOR, nch_col * lanes * 2, d->out_bits + 2, 0,
        "clamp to [0, 2^n - 1]");
    add(&l, SPANFX_UNIT_OUTPUT, SPANFX_PART_REGISTER, nch_col * lanes, d->out_bits, 0, "output codes");
    return l.n;
}

double spanfx_part_ge(const spanfx_part *q)
{
    const double n = q->count, a = q->a, b = q->b;
    switch (q->kind) {
    case SPANFX_PART_ADDER: return n * 8.0 * a;
    case SPANFX_PART_COMPARATOR: return n * 6.0 * a;
    case SPANFX_PART_REGISTER: return n * 6.0 * a;
    case SPANFX_PART_MUX: return n * 2.5 * a;
    case SPANFX_PART_MULTIPLIER: return n * 7.0 * a * b;
    case SPANFX_PART_DIVIDER: return n * (8.0 * b + 6.0 * (a + b));
    case SPANFX_PART_ROM: return n * 0.3 * a;
    case SPANFX_PART_RAM: return n * 1.5 * a;
    default: return 0.0;
    }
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
