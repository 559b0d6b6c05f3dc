/* edgewalk.h: the edge walker: a Bresenham DDA per edge giving each scanline's span.
 *
 * Registers per edge: i, the first pixel column at or right of the edge on the current
 * scanline, and r = i U dy - N in [0, U dy) (setup.h defines N, U, dy). A step to the next
 * scanline adds the edge's quotient qs to i and subtracts its remainder rs from r, with a carry
 * into i when r goes negative: exact, no drift, no division per scanline. The span of a
 * scanline is [i_left, i_right).
 *
 * The left edge also carries the attribute start values: loaded from the plane at the edge's
 * first visible scanline (spanfx_setup_start), then stepped by gy + qs gx, or gy + (qs + 1) gx
 * on a carry, in the wrap-around accumulator sQ(dda_int_bits).(dda_frac_bits). Each step adds
 * the gradients' rounding error once more: over k scanlines the start value drifts by at most
 * k (|qs| + 2) e_g with e_g the gradient error (setup.h).
 *
 * Tests: tests/c/test_raster.c (spans equal brute-force coverage; the incremental registers
 * equal a fresh initialisation at every scanline).
 */
#ifndef SPANFX_EDGEWALK_H
#define SPANFX_EDGEWALK_H

#include <stdint.h>

#include "setup.h"

typedef struct spanfx_walk_edge {
    const spanfx_edge *e;
    int64_t i, r;
} spanfx_walk_edge;

/* Loads the edge's registers for scanline row `row` (exact division: the edge divider). */
static inline void spanfx_walk_init(spanfx_walk_edge *w, const spanfx_edge *e, int64_t row, int sp)
{
    const int64_t h = INT64_C(1) << sp;
    int64_t yc = (2 * row + 1) * h;
    int64_t n = (e->xa - h) * e->dy + (yc - e->ya) * e->dx;
    w->e = e;
    w->i = fx_div_ceil(n, e->den);
    w->r = w->i * e->den - n;
}

/* A walker's step held in the caller's registers (i, r; the edge's qs, rs and den): the next
 * scanline's column and remainder, and 1 when the column carried (i advanced by qs + 1). No
 * branch: a mesh's carries follow no pattern a predictor learns. */
static inline int spanfx_walk_step_regs(int64_t *i, int64_t *r, int64_t qs, int64_t rs, int64_t den)
{
    *i += qs;
    *r -= rs;
    const int carry = *r < 0;
    *r += carry ? den : 0;
    *i += carry;
    return carry;
}

/* Steps to the next scanline; returns 1 when the column carried (i advanced by qs + 1). */
static inline int spanfx_walk_step(spanfx_walk_edge *w)
{
    return spanfx_walk_step_regs(&w->i, &w->r, w->e->qs, w->e->rs, w->e->den);
}

#endif
