/* quant.h: the output quantiser: accumulator value to an n-bit unorm code.
 *
 * Input: v in sQ(dda_int_bits).(dda_frac_bits) (real value v / 2^f). Output: uQ0.n code
 * round(v (2^n - 1) / 2^f) clamped to [0, 2^n - 1], n = out_bits (8, 10, 12, 16), with the
 * design's rounding mode; the multiply by 2^n - 1 is a shift and a subtract. Values outside
 * [0, 1] saturate and count sat[output]. Error: at most 1/2 LSB (round to nearest) or below
 * 1 LSB downward (trunc) relative to the exact value of the register, which is what makes a
 * model with exact attributes bit-identical to the correctly rounded reference.
 * Bound of the product: |v| < 2^(di+f) <= 2^40, times 2^16: < 2^56.
 *
 * Tests: tests/c/test_fixed.c (codes at dyadic values, ties, saturation counts);
 * tests/c/test_blocks.c (the block loops and the RGB interleaving against code by code).
 */
#ifndef SPANFX_QUANT_H
#define SPANFX_QUANT_H

#include <stdint.h>

#include "fixed.h"

typedef struct spanfx_quant_unit {
    int frac_bits;     /* f of the input */
    int out_bits;      /* n */
    fx_round rnd;
    int64_t max_code;  /* 2^n - 1 */
} spanfx_quant_unit;

static inline void spanfx_quant_init(spanfx_quant_unit *q, int frac_bits, int out_bits, fx_round rnd)
{
    q->frac_bits = frac_bits;
    q->out_bits = out_bits;
    q->rnd = rnd;
    q->max_code = (INT64_C(1) << out_bits) - 1;
}

/* The closed form of a span that neither wraps nor clamps (quant.c): pixel k's code is
 * spanfx_quant_code(t0 + k G) with t0 = c (2^n - 1) and G = g (2^n - 1), in modular uint64
 * arithmetic, whose result is exact for such a span. spanfx_quant_linear_fits says whether the
 * span c + k g, k < n, of register reg is one. */
FX_ALWAYS_INLINE uint16_t spanfx_quant_code(uint64_t t, int f, fx_round rnd)
{
    const uint64_t half = UINT64_C(1) << (f - 1);
    return rnd == FX_TRUNC ? (uint16_t)(t >> f)
           : rnd == FX_HALF_UP ? (uint16_t)((t + half) >> f)
                               : (uint16_t)((t + half - 1u + ((t >> f) & 1u)) >> f);
}

static inline int spanfx_quant_linear_fits(const spanfx_quant_unit *q, int64_t c, int64_t g, int64_t n, fx_fmt reg)
{
    const int f = q->frac_bits;
    const int64_t max = q->max_code, half = INT64_C(1) << (f - 1);
    const int64_t cs = fx_wrap(c, reg), gs = fx_wrap(g, reg), end = cs + (n - 1) * gs;
    if (end < fx_min(reg) || end > fx_max(reg)) return 0;
    const int64_t lo = q->rnd == FX_TRUNC ? 0 : -half;
    const int64_t hi = (int64_t)((uint64_t)(max + 1) << f) - (q->rnd == FX_TRUNC ? 0 : half);
    const int64_t t0 = cs * max, tend = t0 + (n - 1) * gs * max;
    return t0 >= lo && t0 < hi && tend >= lo && tend < hi;
}

/* Quantises the span DDA's sequence c + k g (mod 2^w of reg), k = 0..n-1, straight to codes:
 * the adder and the quantiser fused, for spans that need no per-pixel record. A span that never
 * wraps goes by the closed form (quant.c: its clamped ends found by division, a shift per pixel
 * between), one that wraps by the sequential adder, one loop per rounding mode. Bit-identical,
 * codes and saturation count, to spanfx_span_run followed by spanfx_quant_run
 * (tests/c/test_dda.c checks both kinds of span). */
void spanfx_quant_span(const spanfx_quant_unit *q, int64_t c, int64_t g, int64_t n, fx_fmt reg, uint16_t *out,
                       int stride, uint64_t *sat);

/* Quantises n register values into codes written with stride `stride` (interleaved RGB). */
void spanfx_quant_run(const spanfx_quant_unit *q, const int64_t *v, int64_t n, uint16_t *out,
                      int stride, uint64_t *sat);

/* Quantises n pixels of `channels` (3, or 1 for a grey chip, whose one code is driven onto all
 * three) channel arrays into interleaved RGB codes: spanfx_quant_run per channel, then the
 * copies, in one pass. */
void spanfx_quant_rgb(const spanfx_quant_unit *q, const int64_t *const v[3], int channels, int64_t n,
                      uint16_t *rgb, uint64_t *sat);

#endif
