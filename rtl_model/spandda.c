/* spandda.c: span DDA (contract in spandda.h). */
#include "spandda.h"

SPANFX_VECTORISED void spanfx_span_run(int64_t c, int64_t g, int64_t n, fx_fmt reg, int64_t *out)
{
    const int w = fx_width(reg);
    const uint64_t mask = (UINT64_C(1) << w) - 1u, sign = UINT64_C(1) << (w - 1);
    /* The sum runs mod 2^64 and is reduced mod 2^w at the output (2^w divides 2^64, so the
     * value is the adder's): a plain induction, which vectorises; sign extension by
     * xor-subtract keeps the loop branch-free. */
    uint64_t acc = (uint64_t)c;
    const uint64_t step = (uint64_t)g;
    for (int64_t k = 0; k < n; k++, acc += step) out[k] = fx_u2s(((acc & mask) ^ sign) - sign);
}

/* Pixels k in [0, n) with c + k g > hi, for g > 0 and c <= hi. */
static uint64_t above(int64_t c, int64_t g, int64_t n, int64_t hi)
{
    int64_t last_ok = fx_div_floor(hi - c, g);
    return last_ok >= n - 1 ? 0 : (uint64_t)(n - 1 - last_ok);
}

uint64_t spanfx_span_wraps(int64_t c, int64_t g, int64_t n, fx_fmt reg)
{
    if (n <= 0 || g == 0) return 0;
    int64_t lo = fx_min(reg), hi = fx_max(reg);
    /* c is a register value, so in range; ends: c and c + (n-1) g (|g| n < 2^62). */
    int64_t end = c + (n - 1) * g;
    if (end >= lo && end <= hi) return 0;
    if (g > 0) return above(c, g, n, hi);
    return above(-c, -g, n, -lo);
}
