/* trace.h: records at every unit boundary, for golden vectors and their replay.
 *
 * When the engine is given a trace, each unit appends one record per event to the list of its
 * boundary (kinds below, fields in order); without one (NULL) the engine skips every trace
 * call with a single test per span, so tracing costs nothing in normal runs. Records hold raw
 * register codes; csrc/vectors.c packs them into $readmemh files at the register widths of the
 * design (docs/vectors.md). Record order is the engine's order: stream order of primitives,
 * top to bottom within one, left to right, channels in order.
 */
#ifndef SPANFX_TRACE_H
#define SPANFX_TRACE_H

#include <stddef.h>
#include <stdint.h>

typedef enum spanfx_trace_kind {
    SPANFX_TR_LIGHT = 0,     /* light, interp, Lx, Ly, Lz, Hx, Hy, Hz: frame constants */
    SPANFX_TR_MATERIAL,      /* material, light, shininess, ambient r g b, diffuse r g b, specular r g b */
    SPANFX_TR_SETUP_IN,      /* prim, mode, material, verts, x0, y0, x1, y1, x2, y2: the first three vertices */
    SPANFX_TR_SETUP_VERTEX_IN, /* prim, k, x, y: a polygon's vertices from the fourth on */
    SPANFX_TR_SETUP_ATTR_IN, /* prim, ch, a0, a1, a2: boundary codes of the first three vertices */
    SPANFX_TR_SETUP_ATTR_VERTEX_IN, /* prim, ch, k, a: a polygon's codes from the fourth vertex on */
    SPANFX_TR_SETUP_OUT,     /* prim, valid, long_is_left, row_top, row_mid, row_end */
    SPANFX_TR_SETUP_ATTR_OUT,/* prim, ch, c0, gx, gy: a triangle's plane */
    SPANFX_TR_POLY_EDGE,     /* prim, side (0 left, 1 right), index, row_top, row_end: a polygon's edge chains */
    SPANFX_TR_POLY_EDGE_ATTR,/* prim, side, index, ch, fa, gy: an edge's value at its top and step per scanline */
    SPANFX_TR_POLY_SPAN,     /* prim, row, ch, fl, fr, g: edge values and the span gradient (a division per span) */
    SPANFX_TR_EDGE,          /* prim, row, i_left, i_right: span ends before clipping */
    SPANFX_TR_EDGE_ATTR,     /* prim, row, ch, value: left-edge start value at i_left */
    SPANFX_TR_SPAN_IN,       /* prim, row, x0, count, ch, w, start, step: span DDA input after clipping */
    SPANFX_TR_SPAN,          /* prim, row, x, ch, value */
    SPANFX_TR_NORM_IN,       /* prim, row, x, vec, nx, ny, nz */
    SPANFX_TR_NORM_OUT,      /* prim, row, x, vec, ux, uy, uz, zero (1: the degenerate output) */
    SPANFX_TR_SHADE_IN,      /* prim, row, x, material, nx, ny, nz */
    SPANFX_TR_SHADE_OUT,     /* prim, row, x, r, g, b */
    SPANFX_TR_DEPTH,         /* prim, row, x, z, old, pass: the fragment's z code, the buffer's, the test */
    SPANFX_TR_PIXEL,         /* prim, row, x, r, g, b: output codes written to the framebuffer */
    SPANFX_TR_SETUP_INVW_IN, /* prim, k, q: vertex k's 1/w code uQ1.(persp_frac_bits) (interp perspective) */
    SPANFX_TR_PERSP,         /* prim, row, x, ch, aq, q, a: the perspective divider's input and output per channel */
    SPANFX_TR_KINDS
} spanfx_trace_kind;

#define SPANFX_TR_MAX_FIELDS 16

/* Number of fields of a kind. */
int spanfx_trace_fields(int kind);

typedef struct spanfx_trace_list {
    int64_t *v;        /* records x fields, owned */
    size_t n, cap;     /* records used, allocated */
} spanfx_trace_list;

typedef struct spanfx_trace {
    spanfx_trace_list list[SPANFX_TR_KINDS];
    int failed;        /* an allocation failed: the trace is incomplete */
} spanfx_trace;

void spanfx_trace_init(spanfx_trace *t);
void spanfx_trace_free(spanfx_trace *t);

/* Appends one record of `kind` (spanfx_trace_fields(kind) values). */
void spanfx_trace_emit(spanfx_trace *t, int kind, const int64_t *fields);

/* Appends n records of `kind` to be filled in by the caller in any order; returns the first
 * one's fields (NULL when memory ran out, and the trace is then marked failed). */
int64_t *spanfx_trace_reserve(spanfx_trace *t, int kind, size_t n);

#endif
