/* presence.c: the units and datapaths a stream needs (contract in presence.h). */
#include "presence.h"

#include <stdlib.h>
#include <string.h>

#include "edgewalk.h"
#include "polygon.h"

static int grey3(const int64_t *c) { return c[0] == c[1] && c[1] == c[2]; }

/* Marks columns [a, b) of a coverage row; returns 1 when one of them was marked before. */
static int mark(uint64_t *row, int64_t a, int64_t b)
{
    int hit = 0;
    while (a < b) {
        const int64_t w = a >> 6, lo = a & 63, n = b - a < 64 - lo ? b - a : 64 - lo;
        const uint64_t m = (n == 64 ? ~UINT64_C(0) : ((UINT64_C(1) << n) - 1)) << lo;
        hit |= (row[w] & m) != 0;
        row[w] |= m;
        a += n;
    }
    return hit;
}

/* Rows [r0, r1) between two edges, walked from r0 (the walker is exact, so starting an edge
 * afresh at any row gives the columns a continuing walk reaches). */
static int cover_rows(uint64_t *bits, int64_t wpr, int64_t W, int64_t H, const spanfx_edge *le,
                      const spanfx_edge *re, int64_t r0, int64_t r1, int sp)
{
    if (r0 < 0) r0 = 0;
    if (r1 > H) r1 = H;
    if (r0 >= r1) return 0;
    spanfx_walk_edge lw, rw;
    spanfx_walk_init(&lw, le, r0, sp);
    spanfx_walk_init(&rw, re, r0, sp);
    for (int64_t j = r0; j < r1; j++) {
        const int64_t a = lw.i < 0 ? 0 : lw.i, b = rw.i > W ? W : rw.i;
        if (a < b && mark(bits + j * wpr, a, b)) return 1;
        spanfx_walk_step(&lw);
        spanfx_walk_step(&rw);
    }
    return 0;
}

int spanfx_stream_overlaps(const spanfx_design *d, const spanfx_stream *s)
{
    const int64_t W = d->width, H = d->height, wpr = (W + 63) / 64;
    uint64_t *bits = calloc((size_t)(wpr * H), sizeof *bits);
    if (!bits) return -1;
    /* coverage needs only the edges: set up every primitive as flat */
    spanfx_setup_unit su;
    spanfx_setup_init(&su, d, fx_sq(d->dda_int_bits, d->dda_frac_bits), d->color_frac_bits);
    spanfx_counters scratch;
    memset(&scratch, 0, sizeof scratch);
    int hit = 0;
    for (int64_t p = 0; p < s->n_prims && !hit; p++) {
        const int64_t v = s->prim_offsets[p];
        const int nv = (int)(s->prim_offsets[p + 1] - v);
        if (nv == 3) {
            spanfx_setup_out o;
            if (!spanfx_setup_triangle(&su, s->xq + v, s->yq + v, NULL, 0, -1, s->flat_q + p * 3, &o, &scratch))
                continue;
            const spanfx_edge *lng = &o.edge[0], *top = &o.edge[1], *bot = &o.edge[2];
            hit = o.long_is_left
                      ? cover_rows(bits, wpr, W, H, lng, top, o.row_top, o.row_mid, d->subpixel_bits) ||
                            cover_rows(bits, wpr, W, H, lng, bot, o.row_mid, o.row_end, d->subpixel_bits)
                      : cover_rows(bits, wpr, W, H, top, lng, o.row_top, o.row_mid, d->subpixel_bits) ||
                            cover_rows(bits, wpr, W, H, bot, lng, o.row_mid, o.row_end, d->subpixel_bits);
            continue;
        }
        spanfx_poly_out po;
        if (!spanfx_poly_setup(&su, nv, s->xq + v, s->yq + v, NULL, 0, -1, s->flat_q + p * 3, &po, &scratch))
            continue;
        /* rows where both chains have a current edge, split wherever either changes edge */
        for (int li = 0; li < po.left.n && !hit; li++)
            for (int ri = 0; ri < po.right.n && !hit; ri++) {
                const spanfx_poly_edge *le = &po.left.edge[li], *re = &po.right.edge[ri];
                const int64_t r0 = le->row_top > re->row_top ? le->row_top : re->row_top;
                const int64_t r1 = le->row_end < re->row_end ? le->row_end : re->row_end;
                if (r0 < r1) hit = cover_rows(bits, wpr, W, H, &le->e, &re->e, r0, r1, d->subpixel_bits);
            }
    }
    free(bits);
    return hit;
}

void spanfx_chip_presence(const spanfx_design *d, const spanfx_stream *s, spanfx_presence *p)
{
    p->interpolated = p->phong = p->specular = p->interp_lights = 0;
    p->n_lights = (int)s->n_lights;
    p->max_shininess = 1;
    p->grey = 1;
    const int64_t nl = s->n_lights;
    for (int64_t k = 0; k < s->n_prims; k++) {
        const int mode = s->prim_shading[k];
        p->interpolated |= mode != SPANFX_SHADE_FLAT;
        if (mode == SPANFX_SHADE_FLAT) p->grey &= grey3(s->flat_q + k * 3);
        if (mode == SPANFX_SHADE_GOURAUD)
            for (int64_t v = s->prim_offsets[k]; v < s->prim_offsets[k + 1]; v++) p->grey &= grey3(s->color_q + v * 3);
        if (mode != SPANFX_SHADE_PHONG) continue;
        p->phong = 1;
        const int64_t m = s->prim_material[k];
        if (m < 0 || m >= s->n_materials) continue;
        p->grey &= grey3(s->mat_ambient_q + m * 3);
        for (int64_t l = 0; l < nl; l++)
            p->grey &= grey3(s->mat_diffuse_q + (m * nl + l) * 3) && grey3(s->mat_specular_q + (m * nl + l) * 3);
        for (int64_t i = 0; i < nl * 3; i++)
            if (s->mat_specular_q[m * nl * 3 + i] != 0) {
                p->specular = 1;
                if (s->mat_shininess[m] > p->max_shininess) p->max_shininess = s->mat_shininess[m];
            }
    }
    if (p->phong)
        for (int64_t k = 0; k < nl; k++) p->interp_lights += s->light_interp[k] != 0;
    p->color_channels = p->grey && !d->force_rgb ? 1 : 3;
    p->overlap = -1;
    if (d->depth_test == SPANFX_DEPTH_AUTO) {
        /* without memory for the check, keep the unit: visibility stays right */
        const int o = spanfx_stream_overlaps(d, s);
        p->overlap = o != 0;
    }
    p->depth = d->depth_test == SPANFX_DEPTH_ON || (d->depth_test == SPANFX_DEPTH_AUTO && p->overlap);
    /* only an interpolated colour or normal is divided: flat colours are constants and z is affine */
    p->persp = d->interp == SPANFX_INTERP_PERSPECTIVE && p->interpolated;
    /* z is interpolated on every primitive, flat ones included: the reciprocal divides its gradients */
    if (p->depth) p->interpolated = 1;
    /* the power unit sits in the shader, so forcing it brings the Phong path with it */
    if (d->force_normalise || d->force_power) p->phong = 1;
    if (d->force_power) p->specular = 1;
}
