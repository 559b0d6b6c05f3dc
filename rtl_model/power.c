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
    if (u->method != SPANFX_POW_LUT && u->method != SPANFX_POW_LUT_LERP) return;
    /* entry i = (i / 2^k)^n, computed at f bits from x = i 2^(f-k) (exact for k <= f) */
    for (int i = 0; i <= (1 << u->k); i++) u->table[i] = (uint32_t)spanfx_power_exact((int64_t)i << (u->f - u->k), u->f, n);
}

static int64_t squaring(int64_t x, int f, int n)
{
    int64_t acc = INT64_C(1) << f, base = x;
    for (int m = n; m > 0; m >>= 1) {
        if (m & 1) acc = (acc * base) >> f;
        if (m > 1) base = (base * base) >> f;
    }
    return acc;
}

/* x / (n - n x + x) with x = X 2^-f: Y = X 2^f / (n (2^f - X) + X), rounded to nearest. */
static int64_t schlick(int64_t X, int f, int n)
{
    int64_t den = (int64_t)n * ((INT64_C(1) << f) - X) + X;
    if (den <= 0) return INT64_C(1) << f;
    int64_t num = X << f;
    return (2 * num + den) / (2 * den);
}

int64_t spanfx_power_eval(const spanfx_power_unit *u, int64_t x)
{
    const int f = u->f, k = u->k;
    switch (u->method) {
    case SPANFX_POW_EXACT: return spanfx_power_exact(x, f, u->n);
    case SPANFX_POW_LUT: return u->table[(x + (INT64_C(1) << (f - k - 1))) >> (f - k)];
    case SPANFX_POW_LUT_LERP: {
        const int sh = f - k;
        int64_t i = x >> sh;
        if (sh == 0 || i >= (INT64_C(1) << k)) return u->table[i];
        int64_t a = u->table[i], b = u->table[i + 1], frac = x & ((INT64_C(1) << sh) - 1);
        return a + (((b - a) * frac) >> sh);
    }
    case SPANFX_POW_SQUARING: return squaring(x, f, u->n);
    default: return schlick(x, f, u->n);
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
