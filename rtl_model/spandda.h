/* spandda.h: the span DDA: one incremental adder per attribute channel across a span.
 *
 * Register format sQ(dda_int_bits).(dda_frac_bits), width w, wrap-around by design. The value
 * at pixel k of a span is the k-th sum c + k g (mod 2^w): the unit may produce many pixels at a
 * time from this closed form and stays bit-identical to the sequential adder. A wrap is never
 * silent: the true (unwrapped) values are linear along the span, so the number of pixels whose
 * value left the register's range is computed exactly from the two ends, per span, and added to
 * wrap[span_dda].
 *
 * Error: a span of n pixels adds n-1 times the gradient's rounding error to its start value's
 * error (setup.h, edgewalk.h); the adders themselves are exact.
 *
 * Tests: tests/c/test_dda.c (sequential adder against the closed form at many widths, wrap
 * counting against a brute-force count); tests/c/test_blocks.c (spanfx_span_run, whose sum
 * runs mod 2^64 and is reduced at the output, against the register adder step by step).
 */
#ifndef SPANFX_SPANDDA_H
#define SPANFX_SPANDDA_H

#include <stdint.h>

#include "fixed.h"

/* Writes n values c + k g (mod 2^w), k = 0..n-1, to out. */
void spanfx_span_run(int64_t c, int64_t g, int64_t n, fx_fmt reg, int64_t *out);

/* Pixels k in [0, n) whose unwrapped value c + k g lies outside the range of reg. */
uint64_t spanfx_span_wraps(int64_t c, int64_t g, int64_t n, fx_fmt reg);

/* spanfx_span_wraps with a span's usual case, its last value inside the register, decided
 * without a call (a span is a dozen pixels on a mesh; the count is the same). */
static inline uint64_t spanfx_span_wraps_inline(int64_t c, int64_t g, int64_t n, fx_fmt reg)
{
    if (n <= 0 || g == 0) return 0;
    const int64_t end = c + (n - 1) * g;
    if (end >= fx_min(reg) && end <= fx_max(reg)) return 0;
    return spanfx_span_wraps(c, g, n, reg);
}

#endif
