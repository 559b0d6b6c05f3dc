/* power.c: specular power unit (contract, methods and error bounds in power.h). */
#include "power.h"

#include "fixed.h"

#define WIDE 62  /* fraction bits of the exact generator */

void spanfx_power_init(spanfx_power_unit *u, const spanfx_design *d)
{
    u->method = d->power_method;
    u->f = d->power_frac_bits;
    u->k = d->power_lut_bits;
    u->n = 0;
}

/* a * b / 2^WIDE, truncated, for a, b <= 2^WIDE. */
static uint64_t mul_wide(uint64_t a, uint64_t b)
{
    int big;
    return fx_shr_mag(fx_mul_u64(a, b), WIDE, FX_TRUNC, &big);
}

int64_t spanfx_power_exact(int64_t x, int f, int n)
{
    uint64_t base = (uint64_t)x << (WIDE - f), acc = UINT64_C(1) << WIDE;
    for (int m = n; m > 0; m >>= 1) {
        if (m & 1) acc = mul_wide(acc, base);
        if (m > 1) base = mul_wide(base, base);
    }
    /* round to nearest at f bits (ties cannot occur within the generator's accuracy) */
    return (int64_t)((acc + (UINT64_C(1) << (WIDE - f - 1))) >> (WIDE - f));
}

void spanfx_power_load(spanfx_power_unit *u, int n)
{
    u->n = n;
    u->zeros = 0;
    if (u->method != SPANFX_POW_LUT && u->method != SPANFX_POW_LUT_LERP) return;
    /* entry i = (i / 2^k)^n, computed at f bits from x = i 2^(f-k) (exact for k <= f) */
    for (int i = 0; i <= (1 << u->k); i++) u->table[i] = (uint32_t)spanfx_power_exact((int64_t)i << (u->f - u->k), u->f, n);
    while (u->zeros <= (1 << u->k) && u->table[u->zeros] == 0) u->zeros++;
}

int spanfx_power_latency(const spanfx_power_unit *u, int max_n)
{
    int bits = 0;
    for (int m = max_n; m > 0; m >>= 1) bits++;
    switch (u->method) {
    case SPANFX_POW_EXACT: return bits + 1;
    case SPANFX_POW_SQUARING: return bits;
    case SPANFX_POW_LUT: return 1;
    default: return 2;
    }
}

int spanfx_power_cycles(const spanfx_power_unit *u, int pipelined)
{
    if (pipelined) return 1;
    int muls = -1;
    for (int m = u->n; m > 0; m >>= 1) muls += (m & 1) + (m > 1);
    switch (u->method) {
    case SPANFX_POW_EXACT:
    case SPANFX_POW_SQUARING: return muls < 1 ? 1 : muls;
    case SPANFX_POW_SCHLICK: return u->f + 2;
    default: return 1;
    }
}
