/* polygon.h: convex polygons by the scanline (bilinear) method: attributes interpolated along
 * the two active edges, then across the span with a per-span gradient.
 *
 * For a scanline at yc the left and right edges (xa, ya, fa) -> (xb, yb, fb) give
 *     f_L = fa + (yc - ya) (fb - fa) / (yb - ya)      (and f_R alike)
 * at the edges' crossings x_L, x_R, and a pixel centre x between them gets
 *     f = f_L + (x - x_L) (f_R - f_L) / (x_R - x_L)
 * which is the seed's bilinear formula f = (1-g)[(1-a) f_A + a f_E] + g[(1-b) f_C + b f_D]. The
 * result depends on the polygon's orientation on screen (the rotated-quad scene shows it).
 *
 * Hardware. Setup splits the polygon at its top and bottom vertices into a left and a right
 * chain of edges, and gives each edge the reciprocal of its height (the reciprocal unit) and
 * an attribute step per scanline, (fb - fa) U / dy in the accumulator format. The edge walker
 * keeps, besides each edge's exact column and remainder (edgewalk.h), its attribute value,
 * stepped per scanline (prestepped to the first scanline's centre when an edge starts). The
 * offset of the first pixel centre from an edge crossing is r / dy exactly (r the walker's
 * remainder, setup.h's units), formed as r times the edge's reciprocal at SPANFX_POLY_XF
 * fraction bits. Per span the walker forms the width x_R - x_L = (i_R - i_L) U + o_L - o_R,
 * one reciprocal of it (the division per span), the span gradient (f_R - f_L) U / width and
 * the start value f_L + g o_L / U at the first pixel; the span DDA does the rest.
 *
 * Coverage is the same exact edge test as for triangles (top-left rule), so it matches the
 * reference's edge functions. The polygon must be convex (the stream check refuses others).
 *
 * Error: the edge value carries the triangle path's edge-stepping error; the per-span gradient
 * adds its reciprocal's relative error times |f_R - f_L| over the span, and the offsets
 * 2^-SPANFX_POLY_XF of a doubled unit times the gradient.
 *
 * Cycles: each scanline's span needs one reciprocal and 2 ch products before it can start; the
 * walker prepares the next span while the span DDA runs the current one (cycles.h).
 *
 * Tests: tests/c/test_polygon.c (coverage against the reference's edge functions on random
 * convex polygons, colours within 1 LSB of the exact bilinear value, orientation dependence).
 */
#ifndef SPANFX_POLYGON_H
#define SPANFX_POLYGON_H

#include <stdint.h>

#include "counters.h"
#include "edgewalk.h"
#include "setup.h"

#define SPANFX_POLY_MAX_VERTS 16
#define SPANFX_POLY_XF 16  /* fraction bits of edge offsets and span widths (doubled units) */

typedef struct spanfx_poly_edge {
    spanfx_edge e;
    spanfx_recip rdy;                  /* reciprocal of dy (doubled units) */
    int64_t row_top, row_end;          /* scanline rows [row_top, row_end) the edge covers */
    int64_t fa[SPANFX_MAX_CHANNELS];   /* attribute at the top vertex, register format */
    int64_t gy[SPANFX_MAX_CHANNELS];   /* attribute step per scanline, register format */
} spanfx_poly_edge;

typedef struct spanfx_poly_chain {
    int n;
    spanfx_poly_edge edge[SPANFX_POLY_MAX_VERTS];
} spanfx_poly_chain;

typedef struct spanfx_poly_out {
    int nch;                           /* interpolated channels (0: flat, c0 holds the colour) */
    int64_t c0[SPANFX_MAX_CHANNELS];   /* flat colour */
    int64_t row_top, row_end;
    spanfx_poly_chain left, right;
} spanfx_poly_out;

/* Sets up a convex polygon of n vertices (codes sQ(ci).(sp)); attr: n rows of nch codes
 * (channel zch, if >= 0, a depth code uQ0.zf), or NULL with flat. Returns 0 for a polygon without area, 1 otherwise. Counts the reciprocals in
 * c. */
int spanfx_poly_setup(const spanfx_setup_unit *u, int n, const int64_t *x, const int64_t *y, const int64_t *attr,
                      int nch, int zch, const int64_t *flat, spanfx_poly_out *o, spanfx_counters *c);

/* The edge's attribute values at the centre of scanline `row` (prestep from its top vertex). */
void spanfx_poly_edge_values(const spanfx_setup_unit *u, const spanfx_poly_edge *pe, int nch, int64_t row,
                             int64_t out[SPANFX_MAX_CHANNELS], spanfx_counters *c);

/* Offset r / dy of the first pixel centre from the edge crossing, at SPANFX_POLY_XF bits. */
int64_t spanfx_poly_offset(const spanfx_setup_unit *u, const spanfx_poly_edge *pe, int64_t r);

/* The span between a left edge (values fl, walker lw) and a right edge (fr, rw): per-pixel
 * gradient g and the start value at column lw->i. Returns 0 when the span has no width. */
int spanfx_poly_span(const spanfx_setup_unit *u, int nch, const spanfx_poly_edge *le, const spanfx_walk_edge *lw,
                     const int64_t fl[SPANFX_MAX_CHANNELS], const spanfx_poly_edge *re, const spanfx_walk_edge *rw,
                     const int64_t fr[SPANFX_MAX_CHANNELS], int64_t g[SPANFX_MAX_CHANNELS],
                     int64_t start[SPANFX_MAX_CHANNELS], spanfx_counters *c);

#endif
