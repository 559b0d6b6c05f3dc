/* setup.h: triangle setup unit: edges for the walker and plane gradients for the span DDA.
 *
 * Coordinates. Vertex positions arrive as sQ(ci).(sp) codes X, Y (subpixel units, y down,
 * pixel (i, j) covers [i, i+1) x [j, j+1)). Setup doubles them (units of 2^-(sp+1) pixel),
 * so every pixel centre (i + 1/2, j + 1/2) sits on the integer point ((2i+1) 2^sp, (2j+1) 2^sp)
 * for every subpixel precision, sp = 0 included. In these units one pixel is U = 2^(sp+1) and
 * half a pixel is h = 2^sp.
 *
 * Edges (exact). For an edge from (xa, ya) to (xb, yb), ya < yb, and a scanline centre yc with
 * ya <= yc < yb, the first pixel whose centre lies at or right of the edge is
 *     i(yc) = ceil(((xa - h) dy + (yc - ya) dx) / (U dy)),   dx = xb - xa, dy = yb - ya.
 * A span is [i(left edge), i(right edge)): a centre exactly on a left edge is drawn and one on
 * a right edge is not; with the half-open scanline range [y_top, y_bottom) this is the top-left
 * fill rule. The walker keeps i and the remainder r = i U dy - N in [0, U dy) and steps them
 * by the quotient and remainder of U dx / (U dy) (a Bresenham DDA), so coverage is exact and
 * identical to the reference's edge-function tests at pixel centres. Bounds: |N| < 2^(2ci+2sp+5),
 * U dy < 2^(ci+2sp+4): both fit int64 for ci <= 15, sp <= 8.
 *
 * Gradients. With vertex 0 as the plane origin, deltas in subpixel units and colour codes
 * (color_frac_bits = cf), the doubled area A = dx1 dy2 - dx2 dy1 and
 *     dC/dx per pixel = (dc1 dy2 - dc2 dy1) 2^sp / A,  dC/dy per pixel = (dc2 dx1 - dc1 dx2) 2^sp / A.
 * The division goes through the reciprocal unit: |numerator| * Y is formed exactly (128-bit
 * product, sign-magnitude, as a divider produces it), shifted to the DDA format
 * sQ(dda_int_bits).(dda_frac_bits) with grad_round applied to the magnitude, and saturated
 * (counted) to the register. Error of a gradient: |g| 2^-rf relative from Y plus half an LSB of
 * the DDA format (round to nearest), or one LSB toward zero with trunc.
 * Range: a gradient is a colour difference over a width; a sliver narrower than
 * |dc| / 2^dda_int_bits pixels needs more than the register holds. It saturates, sat[setup]
 * counts it, and the few pixels the sliver covers may then be wrong by up to the colour range:
 * widen dda_int_bits when a scene's metrics show setup saturation.
 *
 * Start values. The walker loads a left edge's start value at its first visible scanline from
 * the plane origin: c0 + (gx ox + gy oy) / U with ox, oy the offsets of the first pixel centre
 * from vertex 0 in doubled units (prestep on; rounded with grad_round, so within half a DDA LSB
 * of the plane), or c0 + gx ox' + gy oy' with ox', oy' the whole-pixel offsets from the pixel
 * holding vertex 0 (prestep off: the plane is shifted by vertex 0's subpixel offset, an error of
 * up to half a pixel times the gradient). Bound of the product: |g| < 2^(di+df),
 * |o| < 2^(ci+sp+2), two terms: < 2^(di+df+ci+sp+3) <= 2^62 (checked by spanfx_design_check).
 *
 * Zero-area triangles (A = 0) are rejected (prims_degenerate) and draw nothing, like the
 * reference, which covers no pixel centre of a triangle with no interior.
 *
 * Tests: tests/c/test_raster.c (coverage against brute-force edge functions, shared-edge and
 * fan tiling, gradient accuracy against a double evaluation).
 */
#ifndef SPANFX_SETUP_H
#define SPANFX_SETUP_H

#include <stdint.h>

#include "counters.h"
#include "design.h"
#include "recip.h"

/* Attribute channels: 3 colours, or a normal and, per light whose vectors are interpolated
 * (point light or local viewer), its L and H: 3 + 6 x 4; then 1/w with the perspective divider
 * (persp.h), and depth, last, with the depth unit. */
#define SPANFX_MAX_CHANNELS 29

typedef struct spanfx_edge {
    int64_t xa, ya, yb;   /* top and bottom, doubled units */
    int64_t dx, dy;       /* dy > 0 */
    int64_t den;          /* U dy */
    int64_t qs, rs;       /* U dx = qs den + rs, 0 <= rs < den */
} spanfx_edge;

typedef struct spanfx_setup_unit {
    fx_fmt reg;           /* gradient and accumulator format sQ(dda_int_bits).(dda_frac_bits) */
    int sp;               /* subpixel bits */
    int cf;               /* fraction bits of the boundary codes of the attributes */
    int zf;               /* fraction bits of the boundary depth codes (depth_bits) */
    int prestep;
    fx_round grad_round;
    spanfx_recip_unit recip;
} spanfx_setup_unit;

typedef struct spanfx_setup_out {
    int nch;                          /* interpolated channels (0 flat: c0 holds the constant colour) */
    spanfx_edge edge[3];              /* 0: top to bottom (long), 1: top to middle, 2: middle to bottom */
    int long_is_left;
    int64_t row_top, row_mid, row_end;/* scanline rows [row_top, row_mid) use edge 1, [row_mid, row_end) edge 2 */
    int64_t x0, y0;                   /* plane origin (vertex 0), doubled units */
    int64_t c0[SPANFX_MAX_CHANNELS];  /* plane origin value, register format */
    int64_t gx[SPANFX_MAX_CHANNELS];  /* per pixel in x, register format */
    int64_t gy[SPANFX_MAX_CHANNELS];  /* per pixel in y, register format */
} spanfx_setup_out;

/* Setup for one attribute set: accumulators in `reg`, boundary codes with `in_frac` fraction
 * bits (colours: color_frac_bits; normals: normal_frac_bits). */
void spanfx_setup_init(spanfx_setup_unit *u, const spanfx_design *d, fx_fmt reg, int in_frac);

/* Sets up one triangle. x, y: vertex codes sQ(ci).(sp); attr: 3 rows (one per vertex) of nch
 * attribute codes (Gouraud colours, or Phong normal and light vectors; channel zch, if >= 0, a
 * depth code uQ0.zf), or NULL with flat = the 3 flat colour codes. Returns 0 for a degenerate
 * triangle (nothing to draw), 1 otherwise. Counts saturation of gradients in c. */
int spanfx_setup_triangle(const spanfx_setup_unit *u, const int64_t x[3], const int64_t y[3],
                          const int64_t *attr, int nch, int zch, const int64_t *flat, spanfx_setup_out *o,
                          spanfx_counters *c);

/* An edge from (xa, ya) to (xb, yb), doubled units, ya <= yb: its deltas and the quotient and
 * remainder of its column step (zero for a horizontal edge). */
void spanfx_edge_make(spanfx_edge *e, int64_t xa, int64_t ya, int64_t xb, int64_t yb, int64_t U);

/* First scanline row whose centre (2j+1)h is at or below y: ceil((y - h) / U). */
int64_t spanfx_row_at_or_below(int64_t y, int64_t h, int64_t U);

/* sign(num) |num| 2^k / a as a register value, with r the reciprocal of |a| (sign-magnitude
 * product, grad_round on the magnitude, saturating and counted in sat[setup]). The gradient
 * divider of triangles and the per-edge and per-span dividers of polygons. */
int64_t spanfx_setup_quotient(const spanfx_setup_unit *u, int64_t num, int k, spanfx_recip r, int a_neg,
                              spanfx_counters *c);

/* Value of the plane at the first pixel of a left edge's first visible scanline: pixel (i, j). */
void spanfx_setup_start(const spanfx_setup_unit *u, const spanfx_setup_out *o, int64_t i, int64_t j,
                        int64_t out[SPANFX_MAX_CHANNELS], spanfx_counters *c);

#endif
