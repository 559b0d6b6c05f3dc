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
