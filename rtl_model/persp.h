/* persp.h: the perspective divider: perspective-correct attributes from the span DDA's a/w and 1/w.
 *
 * Under interp = perspective the stream carries each vertex's q = 1/w, normalised per primitive
 * so that its nearest vertex has q = 1 (docs/stream.md: invw_q, uQ1.(persp_frac_bits) = pf, at
 * least one LSB). An attribute a/w divided by 1/w gives a for any common scale of w, so the
 * normalisation costs nothing and keeps q in (0, 1] whatever the scene's depth range. Setup
 * multiplies each vertex's attribute code by its q (one product per vertex and channel on
 * setup's multiplier, narrowed to the accumulator format with grad_round, saturating and counted
 * in sat[setup]) and loads q itself as one more channel: A = a q and Q = q are affine in screen
 * space, so the span DDA interpolates them exactly as it does any attribute (spandda.h). Depth is
 * not divided: window z is affine in screen space already.
 *
 * Input: per pixel the DDA's register values A (one per attribute channel) and Q, both in the
 * accumulator format reg = sQ(di).(f). Output: a = A / Q in reg, per channel.
 *   exact      a = A 2^f / Q correctly rounded (to nearest, ties to even), by a divider with
 *              di + f + 1 quotient bits (the value's di + f and a guard bit; a quotient of 2^di
 *              or more saturates, decided before the rows). |error| <= 1/2 LSB of reg.
 *              Pipelined, one pixel a clock per lane; latency di + f + 2 cycles (a row a
 *              quotient bit, and the rounding).
 *   recip      R ~ 1/Q from a reciprocal unit of its own (recip.h, method nr: a 2^k-entry seed
 *              table, k = persp_recip_seed_bits, persp_recip_iterations Newton-Raphson steps,
 *              mantissa uQ1.rf, rf = persp_recip_frac_bits), then a = |A| R rounded to nearest
 *              even on the magnitude. |error| <= |a| rel + 1/2 LSB, rel the reciprocal's relative
 *              error (recip.h's recurrence: e_0 = 2^-(k+1) + 2^-rf, e_{i+1} = e_i^2 + 3 2^-rf,
 *              rel <= 2 (e_n + 2^-rf), as pyharness/bounds.py recip_rel). Pipelined, one pixel a
 *              clock; latency 2 + 2 iterations (seed, steps, the product).
 *   subdivide  the exact division at pixels 0, N, 2N, ... of the span and at its last pixel
 *              (N = persp_span, a power of two), and between two such points s < e, m = e - s,
 *              pixel s + j gets a_s + floor((2 (a_e - a_s) j + m) / (2 m)): the chord, rounded
 *              half up. |error| <= 1/2 LSB (the points) + 1/2 LSB (the chord's rounding) + the
 *              chord's distance from the hyperbola a(x) = A(x)/Q(x), at most m^2/8 max|a''|
 *              over the segment, a'' = -2 (gQ / Q) a' with gQ Q's gradient per pixel. One
 *              restoring divider per channel (di + f + 2 cycles a point, a quotient bit a clock)
 *              and, for the last segment when m is not N, the chord step d / m by a second
 *              restoring divider (di + f + 2 cycles, after the point it needs); a full
 *              segment's step is a shift.
 * A quotient outside reg saturates and counts sat[persp]; Q <= 0 (an input no primitive with
 * positive vertex q produces within its edges, short of a wrapped or saturated channel) gives 0
 * and counts sat[persp].
 *
 * Cycles (cycles.h): exact and recip keep the span DDA's rate, ceil(n / P) per span of n pixels;
 * subdivide needs D exact points per span (D = ceil(n / N) + 1 when (n - 1) mod N != 0, else
 * ceil(n / N)), so a span costs max(ceil(n / P), (D + partial) (di + f + 2)): long spans run
 * at the lanes' rate, short ones wait for the divider.
 *
 * Bit budget: the relative error of a is that of A and Q together, amplified by 1/Q <= the
 * primitive's w ratio (farthest over nearest vertex): pf must cover log2 of that ratio on top of
 * the output bits, and the accumulators' f as well (design.h's argument, plus log2 of the ratio).
 *
 * Tests: tests/c/test_persp.c (every method against a rational evaluation of A/Q over random
 * registers at several widths: the bounds above, and exact's correct rounding); tests/test_persp.py
 * (the frame against the perspective-correct reference); rtl_model/verilog/spanfx_persp.v, the
 * exact method written from this contract, against unit_persp.hex and persp.hex
 * (tests/test_rtl.py).
 */
#ifndef SPANFX_PERSP_H
#define SPANFX_PERSP_H

#include <stdint.h>

#include "counters.h"
#include "design.h"
#include "fixed.h"
#include "recip.h"

typedef struct spanfx_persp_unit {
    int method;              /* spanfx_persp_method */
    int span;                /* N: pixels between exact divisions (subdivide) */
    fx_fmt reg;              /* the accumulators' format, of A, Q and a */
    spanfx_recip_unit recip; /* method recip's reciprocal */
} spanfx_persp_unit;

void spanfx_persp_init(spanfx_persp_unit *u, const spanfx_design *d, fx_fmt reg);

/* A / Q by the exact divider (every method's exact points), in reg; saturations into *sat. */
int64_t spanfx_persp_exact(const spanfx_persp_unit *u, int64_t a, int64_t q, uint64_t *sat);

/* A / Q by the unit's per-pixel method: exact, or recip. */
int64_t spanfx_persp_divide(const spanfx_persp_unit *u, int64_t a, int64_t q, uint64_t *sat);

/* Pixels [k0, k0 + m) of a span of n pixels whose DDA starts at start[ch] and steps by g[ch]
 * (channels 0 .. na-1 the attributes A, channel na the Q). vals[ch][k - k0] holds the DDA's
 * value of channel ch at pixel k (ch <= na) and receives a, for ch < na. exact and recip
 * divide those values; subdivide takes its exact points from the DDA's closed form (spandda.h),
 * which may lie outside the piece, so that a span drawn in pieces divides as one. */
void spanfx_persp_span(const spanfx_persp_unit *u, const int64_t *start, const int64_t *g, int na,
                       int64_t n, int64_t k0, int64_t m, int64_t *const *vals, uint64_t *sat);

/* Busy cycles of a span of n pixels on `lanes` lanes, and the divider's pipeline depth. */
uint64_t spanfx_persp_span_cycles(const spanfx_persp_unit *u, int64_t n, int lanes);
int spanfx_persp_latency(const spanfx_persp_unit *u);

#endif
