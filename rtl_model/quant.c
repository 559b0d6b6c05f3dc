/* quant.c: output quantiser (contract in quant.h). */
#include "quant.h"

enum { QB = 256 };

/* v (2^n - 1), the value a code narrows */
FX_ALWAYS_INLINE int64_t quant_scaled(int ob, int64_t v)
{
    return fx_u2s((uint64_t)v << ob) - v;
}

/* The codes of m <= QB register values into code[], returning the number clamped: a vector
 * loop. */
FX_ALWAYS_INLINE uint64_t quant_block(const spanfx_quant_unit *q, const int64_t *v, int m, uint16_t *code)
{
    const int ob = q->out_bits, fb = q->frac_bits;
    const fx_fmt cf = fx_uq(0, ob); /* codes 0 .. 2^n - 1 */
    for (int k = 0; k < m; k++) code[k] = (uint16_t)fx_narrow(quant_scaled(ob, v[k]), fb, cf, q->rnd, FX_SAT, NULL);
    /* a clamped value gives code 0 or 2^n - 1: only a block with such a code is counted value
     * by value (a minimum and maximum over 16-bit codes, where a count per value would widen
     * each compare to a 64-bit add) */
    uint16_t cmin = UINT16_MAX, cmax = 0;
    for (int k = 0; k < m; k++) {
        cmin = code[k] < cmin ? code[k] : cmin;
        cmax = code[k] > cmax ? code[k] : cmax;
    }
    uint64_t events = 0;
    if (m > 0 && (cmin == 0 || cmax == fx_max(cf)))
        for (int k = 0; k < m; k++) (void)fx_narrow(quant_scaled(ob, v[k]), fb, cf, q->rnd, FX_SAT, &events);
    return events;
}

SPANFX_VECTORISED void spanfx_quant_run(const spanfx_quant_unit *q, const int64_t *v, int64_t n, uint16_t *out,
                                        int stride, uint64_t *sat)
{
    /* codes a block at a time into a buffer, then stored with the stride */
    uint16_t code[QB];
    uint64_t events = 0;
    for (int64_t k0 = 0; k0 < n; k0 += QB) {
        const int m = (int)(n - k0 < QB ? n - k0 : QB);
        events += quant_block(q, v + k0, m, code);
        uint16_t *o = out + k0 * stride;
        for (int k = 0; k < m; k++) o[k * stride] = code[k];
    }
    SPANFX_COUNT(*sat, events);
}

SPANFX_VECTORISED void spanfx_quant_rgb(const spanfx_quant_unit *q, const int64_t *const v[3], int channels,
                                        int64_t n, uint16_t *rgb, uint64_t *sat)
{
    uint16_t code[3][QB];
    const uint16_t *c1 = code[channels > 1 ? 1 : 0], *c2 = code[channels > 1 ? 2 : 0];
    uint64_t events = 0;
    for (int64_t k0 = 0; k0 < n; k0 += QB) {
        const int m = (int)(n - k0 < QB ? n - k0 : QB);
        for (int ch = 0; ch < channels; ch++) events += quant_block(q, v[ch] + k0, m, code[ch]);
        uint16_t *o = rgb + k0 * 3;
        for (int k = 0; k < m; k++) {
            o[3 * k] = code[0][k];
            o[3 * k + 1] = c1[k];
            o[3 * k + 2] = c2[k];
        }
    }
    SPANFX_COUNT(*sat, events);
}

/* One fused loop; ROUND computes the code from t = v (2^n - 1) at f fraction bits. */
#define QUANT_SPAN_LOOP(ROUND)                                                       \
    for (int64_t k = 0; k < n; k++) {                                                \
        const int64_t v = fx_u2s((acc ^ sign) - sign);                               \
        const int64_t t = fx_u2s((uint64_t)v << ob) - v;                             \
        int64_t code;                                                                \
        ROUND;                                                                       \
        SPANFX_COUNT(events, (uint64_t)(code < 0) + (uint64_t)(code > max));         \
        code = code < 0 ? 0 : (code > max ? max : code);                             \
        out[k * stride] = (uint16_t)code;                                            \
        acc = (acc + step) & mask;                                                   \
    }

/* A span whose adder never wraps (the usual case: start values saturate, see spandda.h). Then
 * t = v (2^n - 1) is linear along the span, t_k = t_0 + k G with G = g (2^n - 1), exactly
 * (|t| < 2^56 inside the register's range). The code is monotone in k, so the pixels that clamp
 * are a prefix and a suffix, found by division from the thresholds of the rounding mode:
 *     code >= 0    iff t >= lo,  lo = 0 (trunc) or -2^(f-1) (half_up, half_even)
 *     code <= max  iff t <  hi,  hi = (max + 1) 2^f, less 2^(f-1) when rounding to nearest
 * (half_even rounds the tie at max + 1/2 up, since max = 2^n - 1 is odd). Between them the
 * code is (t + bias) >> f on a non-negative operand, bias 0, 2^(f-1), or for half_even
 * 2^(f-1) - 1 + bit f of t (which decides the tie toward the even code): no clamp, no
 * branch, one add per pixel, the same codes as the sequential loop. */
static void quant_span_linear(const spanfx_quant_unit *q, int64_t c, int64_t g, int64_t n, uint16_t *out, int stride,
                              uint64_t *sat)
{
    const int f = q->frac_bits;
    const int64_t max = q->max_code, half = INT64_C(1) << (f - 1);
    const int64_t t0 = c * max, G = g * max;
    const int64_t lo = q->rnd == FX_TRUNC ? 0 : -half;
    const int64_t hi = (int64_t)((uint64_t)(max + 1) << f) - (q->rnd == FX_TRUNC ? 0 : half);
    /* [a, b): the pixels without clamp; before a the code is `first`, from b on `last` */
    int64_t a, b;
    uint16_t first = 0, last = 0;
    const int64_t tend = t0 + (n - 1) * G; /* monotone: both ends inside means no clamp at all */
    if (t0 >= lo && t0 < hi && tend >= lo && tend < hi) {
        a = 0;
        b = n;
    } else if (G > 0) {
        a = t0 >= lo ? 0 : fx_div_ceil(lo - t0, G);
        b = t0 >= hi ? 0 : fx_div_ceil(hi - t0, G);
        first = 0;
        last = (uint16_t)max;
    } else if (G < 0) {
        a = t0 < hi ? 0 : fx_div_floor(t0 - hi, -G) + 1;
        b = t0 < lo ? 0 : fx_div_floor(t0 - lo, -G) + 1;
        first = (uint16_t)max;
        last = 0;
    } else {
        const int inside = t0 >= lo && t0 < hi;
        a = inside ? 0 : n;
        b = n;
        first = (uint16_t)(t0 < lo ? 0 : max);
        last = first;
    }
    if (a > n) a = n;
    if (b > n) b = n;
    if (b < a) b = a;
    for (int64_t k = 0; k < a; k++) out[k * stride] = first;
    for (int64_t k = b; k < n; k++) out[k * stride] = last;
    SPANFX_COUNT(*sat, (uint64_t)(a + (n - b)));
    uint64_t t = (uint64_t)t0 + (uint64_t)a * (uint64_t)G;
    const uint64_t step = (uint64_t)G;
    uint16_t *o = out + a * stride;
    const int64_t m = b - a;
    switch (q->rnd) {
    case FX_TRUNC:
        for (int64_t k = 0; k < m; k++, t += step) o[k * stride] = spanfx_quant_code(t, f, FX_TRUNC);
        break;
    case FX_HALF_UP:
        for (int64_t k = 0; k < m; k++, t += step) o[k * stride] = spanfx_quant_code(t, f, FX_HALF_UP);
        break;
    default:
        for (int64_t k = 0; k < m; k++, t += step) o[k * stride] = spanfx_quant_code(t, f, FX_HALF_EVEN);
        break;
    }
}

void spanfx_quant_span(const spanfx_quant_unit *q, int64_t c, int64_t g, int64_t n, fx_fmt reg, uint16_t *out,
                       int stride, uint64_t *sat)
{
    const int w = fx_width(reg), f = q->frac_bits, ob = q->out_bits;
    const uint64_t mask = (UINT64_C(1) << w) - 1u, sign = UINT64_C(1) << (w - 1);
    const int64_t max = q->max_code, half = INT64_C(1) << (f - 1);
    if (n <= 0) return;
    /* c is a register value, so the span stays inside the register iff its last value does */
    const int64_t cs = fx_wrap(c, reg), gs = fx_wrap(g, reg), end = cs + (n - 1) * gs;
    if (end >= fx_min(reg) && end <= fx_max(reg)) {
        quant_span_linear(q, cs, gs, n, out, stride, sat);
        return;
    }
    uint64_t acc = (uint64_t)c & mask, step = (uint64_t)g & mask, events = 0;
    switch (q->rnd) {
    case FX_TRUNC:
        QUANT_SPAN_LOOP(code = fx_floor_shr(t, f))
        break;
    case FX_HALF_UP:
        QUANT_SPAN_LOOP(code = fx_floor_shr(t + half, f))
        break;
    default:
        QUANT_SPAN_LOOP({
            const int64_t q0 = fx_floor_shr(t, f);
            const int64_t rem = t - (int64_t)((uint64_t)q0 << f);
            code = q0 + (int64_t)((rem > half) | ((rem == half) & (q0 & 1)));
        })
        break;
    }
    SPANFX_COUNT(*sat, events);
}
