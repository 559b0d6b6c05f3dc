/* engine.c: the span engine pipeline (contract in engine.h, cycle model in cycles.h). */
#include "engine.h"

#include <stdio.h>
#include <string.h>

#include "cycles.h"
#include "edgewalk.h"
#include "quant.h"
#include "setup.h"
#include "spandda.h"

/* Pixels the span DDA hands to the quantiser at a time. */
#define SPAN_CHUNK 256

const char *spanfx_unit_name(int unit)
{
    static const char *const names[SPANFX_UNIT_COUNT] = {"input", "setup", "recip", "edge_walk",
                                                         "span_dda", "output"};
    return unit >= 0 && unit < SPANFX_UNIT_COUNT ? names[unit] : NULL;
}

int spanfx_stream_check(const spanfx_design *d, const spanfx_stream *s, char *err, size_t errlen)
{
    if (s->n_prims < 0 || s->n_verts < 0) {
        snprintf(err, errlen, "stream: negative primitive or vertex count");
        return -1;
    }
    if (s->prim_offsets[0] != 0 || s->prim_offsets[s->n_prims] != s->n_verts) {
        snprintf(err, errlen, "stream: prim_offsets must start at 0 and end at n_verts = %lld",
                 (long long)s->n_verts);
        return -1;
    }
    fx_fmt pos = fx_sq(d->coord_int_bits, d->subpixel_bits);
    fx_fmt col = fx_uq(d->color_int_bits, d->color_frac_bits);
    for (int64_t p = 0; p < s->n_prims; p++) {
        int64_t n = s->prim_offsets[p + 1] - s->prim_offsets[p];
        if (n != 3) {
            snprintf(err, errlen, "stream: primitive %lld has %lld vertices; this engine takes triangles",
                     (long long)p, (long long)n);
            return -1;
        }
        if (s->prim_shading[p] > SPANFX_SHADE_GOURAUD) {
            snprintf(err, errlen, "stream: primitive %lld has shading mode %d; allowed 0 (flat), 1 (gouraud)",
                     (long long)p, (int)s->prim_shading[p]);
            return -1;
        }
        for (int k = 0; k < 3; k++) {
            int64_t v = s->flat_q[p * 3 + k];
            if (v < fx_min(col) || v > fx_max(col)) {
                snprintf(err, errlen, "stream: flat_q[%lld][%d] = %lld outside uQ%d.%d [0, %lld]",
                         (long long)p, k, (long long)v, d->color_int_bits, d->color_frac_bits,
                         (long long)fx_max(col));
                return -1;
            }
        }
    }
    for (int64_t v = 0; v < s->n_verts; v++) {
        if (s->xq[v] < fx_min(pos) || s->xq[v] > fx_max(pos) || s->yq[v] < fx_min(pos) ||
            s->yq[v] > fx_max(pos)) {
            snprintf(err, errlen, "stream: vertex %lld position (%lld, %lld) outside sQ%d.%d [%lld, %lld]",
                     (long long)v, (long long)s->xq[v], (long long)s->yq[v], d->coord_int_bits,
                     d->subpixel_bits, (long long)fx_min(pos), (long long)fx_max(pos));
            return -1;
        }
        for (int k = 0; k < 3; k++) {
            int64_t c = s->color_q[v * 3 + k];
            if (c < fx_min(col) || c > fx_max(col)) {
                snprintf(err, errlen, "stream: color_q[%lld][%d] = %lld outside uQ%d.%d [0, %lld]",
                         (long long)v, k, (long long)c, d->color_int_bits, d->color_frac_bits,
                         (long long)fx_max(col));
                return -1;
            }
        }
    }
    return 0;
}

typedef struct raster_ctx {
    const spanfx_design *d;
    const spanfx_setup_unit *su;
    spanfx_quant_unit q;
    fx_fmt reg;
    uint16_t *rgb;
    int32_t *prim_id;
    spanfx_counters *c;
} raster_ctx;

/* One span [il, ir) on row j with left start values cl: clip, run the DDA and quantiser.
 * Returns the span's cycles. */
static uint64_t span(raster_ctx *x, const spanfx_setup_out *o, int64_t j, int64_t il, int64_t ir,
                     const int64_t cl[SPANFX_MAX_CHANNELS], int32_t prim)
{
    const int64_t W = x->d->width;
    int64_t a = il < 0 ? 0 : il, b = ir > W ? W : ir;
    if (a >= b) return 0;
    int64_t n = b - a;
    spanfx_counters *c = x->c;
    uint16_t *row = x->rgb + (j * W + a) * 3;
    int64_t vals[SPAN_CHUNK];
    for (int ch = 0; ch < SPANFX_MAX_CHANNELS; ch++) {
        int64_t g = o->gx[ch];
        int64_t start = fx_add_wrap(cl[ch], fx_mul_wrap(g, a - il, x->reg), x->reg);
        c->wrap[SPANFX_UNIT_SPAN_DDA] += spanfx_span_wraps(start, g, n, x->reg);
        for (int64_t k0 = 0; k0 < n; k0 += SPAN_CHUNK) {
            int64_t m = n - k0 < SPAN_CHUNK ? n - k0 : SPAN_CHUNK;
            int64_t s0 = fx_add_wrap(start, fx_mul_wrap(g, k0, x->reg), x->reg);
            spanfx_span_run(s0, g, m, x->reg, vals);
            spanfx_quant_run(&x->q, vals, m, row + k0 * 3 + ch, 3, &c->sat[SPANFX_UNIT_OUTPUT]);
        }
    }
    int32_t *ids = x->prim_id + j * W + a;
    for (int64_t k = 0; k < n; k++) ids[k] = prim;
    uint64_t cyc = spanfx_cycles_span(n, x->d->pixels_per_clock);
    c->busy[SPANFX_UNIT_SPAN_DDA] += cyc;
    c->busy[SPANFX_UNIT_OUTPUT] += cyc;
    c->spans++;
    c->pixels_shaded += (uint64_t)n;
    return cyc;
}

/* Walks rows [r0, r1) between a left and a right edge. `left_fresh`: the left edge starts in
 * this segment, so its start values are loaded from the plane; otherwise cl carries on.
 * Returns the segment's raster cycles. */
static uint64_t segment(raster_ctx *x, const spanfx_setup_out *o, const spanfx_edge *le,
                        const spanfx_edge *re, int64_t r0, int64_t r1, int left_fresh,
                        spanfx_walk_edge *lw, spanfx_walk_edge *rw, int64_t cl[SPANFX_MAX_CHANNELS],
                        int32_t prim)
{
    const spanfx_design *d = x->d;
    int64_t H = d->height;
    if (r0 < 0) r0 = 0;
    if (r1 > H) r1 = H;
    if (r0 >= r1) return 0;
    spanfx_counters *c = x->c;
    uint64_t cyc = 0;
    if (left_fresh || lw->e != le) {
        spanfx_walk_init(lw, le, r0, d->subpixel_bits);
        spanfx_setup_start(x->su, o, lw->i, r0, cl, c);
        uint64_t load = 1u + (uint64_t)o->nch;
        c->busy[SPANFX_UNIT_EDGE_WALK] += load;
        cyc += load;
    }
    if (rw->e != re) spanfx_walk_init(rw, re, r0, d->subpixel_bits);
    int64_t step_a[SPANFX_MAX_CHANNELS], step_b[SPANFX_MAX_CHANNELS];
    for (int ch = 0; ch < SPANFX_MAX_CHANNELS; ch++) {
        step_a[ch] = fx_add_wrap(o->gy[ch], fx_mul_wrap(o->gx[ch], le->qs, x->reg), x->reg);
        step_b[ch] = fx_add_wrap(step_a[ch], o->gx[ch], x->reg);
    }
    const uint64_t walk = (uint64_t)d->scanline_cycles;
    for (int64_t j = r0; j < r1; j++) {
        uint64_t sc = span(x, o, j, lw->i, rw->i, cl, prim);
        cyc += sc > walk ? sc : walk;
        c->busy[SPANFX_UNIT_EDGE_WALK] += walk;
        c->scanlines++;
        /* Stepping past the last row leaves a continuing edge ready for the next segment. */
        int carry = spanfx_walk_step(lw);
        spanfx_walk_step(rw);
        for (int ch = 0; ch < o->nch; ch++)
            cl[ch] = fx_add_wrap(cl[ch], carry ? step_b[ch] : step_a[ch], x->reg);
    }
    return cyc;
}

int spanfx_engine_run(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb,
                      int32_t *prim_id, spanfx_counters *c, char *err, size_t errlen)
{
    memset(c, 0, sizeof *c);
    if (spanfx_design_check(d, err, errlen) != 0) return -1;
    if (spanfx_stream_check(d, s, err, errlen) != 0) return -1;
    const int64_t npix = (int64_t)d->width * d->height;
    memset(rgb, 0, (size_t)npix * 3 * sizeof *rgb);
    for (int64_t k = 0; k < npix; k++) prim_id[k] = -1;

    spanfx_setup_unit su;
    spanfx_setup_init(&su, d);
    raster_ctx x;
    x.d = d;
    x.su = &su;
    x.reg = su.reg;
    x.rgb = rgb;
    x.prim_id = prim_id;
    x.c = c;
    spanfx_quant_init(&x.q, d->dda_frac_bits, d->out_bits, (fx_round)d->out_round);
    spanfx_cycle_acc acc;
    spanfx_cycles_begin(&acc, d);
    c->prims_in = (uint64_t)s->n_prims;

    for (int64_t p = 0; p < s->n_prims; p++) {
        const int64_t v = s->prim_offsets[p];
        const int gouraud = s->prim_shading[p] == SPANFX_SHADE_GOURAUD;
        spanfx_setup_out o;
        int ok = spanfx_setup_triangle(&su, s->xq + v, s->yq + v, gouraud ? s->color_q + v * 3 : NULL,
                                       s->flat_q + p * 3, &o, c);
        /* The reciprocal and gradient products run only for Gouraud triangles with an area. */
        uint64_t setup = spanfx_cycles_setup(d, &su.recip, gouraud && ok ? SPANFX_MAX_CHANNELS : 0);
        c->busy[SPANFX_UNIT_SETUP] += setup;
        if (!ok) {
            c->prims_degenerate++;
            spanfx_cycles_add(&acc, setup, 0);
            continue;
        }
        const spanfx_edge *L0, *R0, *L1, *R1;
        if (o.long_is_left) {
            L0 = L1 = &o.edge[0];
            R0 = &o.edge[1];
            R1 = &o.edge[2];
        } else {
            R0 = R1 = &o.edge[0];
            L0 = &o.edge[1];
            L1 = &o.edge[2];
        }
        spanfx_walk_edge lw = {NULL, 0, 0}, rw = {NULL, 0, 0};
        int64_t cl[SPANFX_MAX_CHANNELS] = {0, 0, 0};
        uint64_t spans_before = c->spans;
        uint64_t raster = segment(&x, &o, L0, R0, o.row_top, o.row_mid, 1, &lw, &rw, cl, (int32_t)p);
        raster += segment(&x, &o, L1, R1, o.row_mid, o.row_end, 0, &lw, &rw, cl, (int32_t)p);
        if (c->spans > spans_before) c->prims_drawn++;
        spanfx_cycles_add(&acc, setup, raster);
    }
    c->cycles_total = spanfx_cycles_end(&acc);
    return 0;
}
