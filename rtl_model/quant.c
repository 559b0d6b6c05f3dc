/* quant.c: output quantiser (contract in quant.h). */
#include "quant.h"

void spanfx_quant_run(const spanfx_quant_unit *q, const int64_t *v, int64_t n, uint16_t *out,
                      int stride, uint64_t *sat)
{
    uint64_t events = 0;
    for (int64_t k = 0; k < n; k++) {
        int64_t t = fx_u2s((uint64_t)v[k] << q->out_bits) - v[k];
        int64_t code = fx_shr(t, q->frac_bits, q->rnd);
        if (code < 0) { code = 0; events++; }
        if (code > q->max_code) { code = q->max_code; events++; }
        out[k * stride] = (uint16_t)code;
    }
    *sat += events;
}

/* One fused loop; ROUND computes the code from t = v (2^n - 1) at f fraction bits. */
#define QUANT_SPAN_LOOP(ROUND)                                                       \
    for (int64_t k = 0; k < n; k++) {                                                \
        const int64_t v = fx_u2s((acc ^ sign) - sign);                               \
        const int64_t t = fx_u2s((uint64_t)v << ob) - v;                             \
        int64_t code;                                                                \
        ROUND;                                                                       \
        events += (uint64_t)(code < 0) + (uint64_t)(code > max);                     \
        code = code < 0 ? 0 : (code > max ? max : code);                             \
        out[k * stride] = (uint16_t)code;                                            \
        acc = (acc + step) & mask;                                                   \
    }

void spanfx_quant_span(const spanfx_quant_unit *q, int64_t c, int64_t g, int64_t n, fx_fmt reg, uint16_t *out,
                       int stride, uint64_t *sat)
{
    const int w = fx_width(reg), f = q->frac_bits, ob = q->out_bits;
    const uint64_t mask = (UINT64_C(1) << w) - 1u, sign = UINT64_C(1) << (w - 1);
    const int64_t max = q->max_code, half = INT64_C(1) << (f - 1);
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
    *sat += events;
}
