/* recip.c: reciprocal unit (contract and error bounds in recip.h). */
#include "recip.h"

void spanfx_recip_init(spanfx_recip_unit *u, const spanfx_design *d)
{
    spanfx_recip_init_with(u, d->recip_method, d->recip_frac_bits, d->recip_seed_bits, d->recip_iterations);
}

void spanfx_recip_init_with(spanfx_recip_unit *u, int method, int frac_bits, int seed_bits, int iterations)
{
    u->method = method;
    u->frac_bits = frac_bits;
    u->seed_bits = seed_bits;
    u->iterations = iterations;
    /* Entry i covers m in [1 + i/2^k, 1 + (i+1)/2^k); it holds round(2^rf / midpoint)
     * = round(2^(rf+k+1) / (2^(k+1) + 2i + 1)), computed as floor((2N + D) / 2D). */
    int k = u->seed_bits, rf = u->frac_bits;
    for (int i = 0; i < (1 << k); i++) {
        uint64_t num = UINT64_C(1) << (rf + k + 1);
        uint64_t den = (UINT64_C(1) << (k + 1)) + 2u * (uint64_t)i + 1u;
        u->rom[i] = (uint32_t)((2u * num + den) / (2u * den));
    }
}

int spanfx_recip_cycles(const spanfx_recip_unit *u)
{
    if (u->method == SPANFX_RECIP_EXACT) return u->frac_bits + 2;
    return 1 + 2 * u->iterations;
}

/* Restoring long division of 2^(rf+n-1) by a, rounded to nearest even. */
/* The restoring divider's rf + 2 quotient bits of 2^(n-1) / a, a in [2^(n-1), 2^n), and its
 * rounding: half to even on the guard bit and the remainder. The model takes the quotient's
 * bits as many at a time as a 64-bit division holds (the remainder stays below a, so
 * 64 - n bits), which are the bits the rows of the divider produce one at a time. */
static uint64_t recip_exact(uint64_t a, int n, int rf)
{
    uint64_t rem = UINT64_C(1) << (n - 1);
    uint64_t q = rem / a;
    rem %= a;
    for (int bits = rf + 1; bits > 0;) {
        const int c = bits < 64 - n ? bits : 64 - n;
        rem <<= c;
        q = (q << c) | (rem / a);
        rem %= a;
        bits -= c;
    }
    uint64_t guard = q & 1u;
    q >>= 1;
    if (guard && (rem != 0 || (q & 1u))) q += 1u;
    return q;
}

static uint64_t recip_nr(const spanfx_recip_unit *u, uint64_t a, int n)
{
    int rf = u->frac_bits, k = u->seed_bits;
    int g = rf + 1;
    /* m as uQ1.g, truncated: M = floor(a * 2^(g - n + 1)). */
    uint64_t M = (n - 1 <= g) ? a << (g - (n - 1)) : a >> ((n - 1) - g);
    uint64_t idx = (M >> (g - k)) & ((UINT64_C(1) << k) - 1u);
    uint64_t y = u->rom[idx];
    const uint64_t one_g = UINT64_C(1) << g;
    for (int it = 0; it < u->iterations; it++) {
        /* p = m*y as uQ2.(rf+1), truncated; t = 2 - p, uQ1.(rf+1); y' = y*t truncated. */
        uint64_t p = (M * y) >> rf;
        uint64_t two = 2u * one_g;
        uint64_t t = p >= two ? 0 : two - p;
        y = (y * t) >> g;
    }
    uint64_t lo = UINT64_C(1) << (rf - 1), hi = UINT64_C(1) << rf;
    if (y < lo) y = lo;
    if (y > hi) y = hi;
    return y;
}

spanfx_recip spanfx_recip_eval(const spanfx_recip_unit *u, uint64_t a, spanfx_counters *c)
{
    spanfx_recip r;
    int n = fx_bitlen(a);
    r.mant = u->method == SPANFX_RECIP_EXACT ? recip_exact(a, n, u->frac_bits) : recip_nr(u, a, n);
    r.shift = u->frac_bits + n - 1;
    if (c) SPANFX_COUNT(c->busy[SPANFX_UNIT_RECIP], (uint64_t)spanfx_recip_cycles(u));
    return r;
}

