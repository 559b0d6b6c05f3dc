/* power.h: the specular power unit, y = x^n for the specular term.
 *
 * Input x in uQ1.f (f = power_frac_bits), domain [0, 1] (the shader clamps N.H or R.V to it);
 * n, the material's shininess, an integer 1..2048. Output y in uQ1.f, range [0, 1].
 *
 * Methods and their error, in output LSB (2^-f), enforced by tests/c/test_power.c over every
 * input code x at f = 8, 12, 16 (k = 6, 8, 8) for n in {1, 2, 3, 8, 32, 100, 128, 1024, 2048},
 * with monotonicity (y non-decreasing in x); `test_power -v` prints the measured figures:
 *   exact     x^n by square-and-multiply on 62-bit fractions (128-bit products, truncated; the
 *             result is within n 2^-61 of x^n), rounded to nearest: <= 0.5 LSB + 2^-40, either
 *             direction. Integer arithmetic only, so the same on every compiler and C library.
 *   lut       table of 2^k + 1 entries (k = power_lut_bits) of (i / 2^k)^n for the material's n,
 *             loaded per material; y = T[round(x 2^k)]. Error up to the function's change over
 *             half an interval: <= min(1, n 2^-(k+1)) in value plus 0.5 LSB, either direction;
 *             for large n and small k most of the range (n 1024, k 8: 0.86 of it measured).
 *   lut_lerp  the same table, linear interpolation between entries (one multiply, truncated).
 *             x^n is convex, so the chord lies above: error <= n(n-1)/8 2^-2k in value plus 1.5
 *             LSB, upward except for up to 1.5 LSB of entry rounding and truncation.
 *   squaring  square-and-multiply at f bits with each product truncated (for n a power of two
 *             pure repeated squaring, log2 n multiplies). Always downward. A squaring doubles
 *             the error it inherits while x^(2^j) is near 1, so the error grows with n until
 *             x^n itself has decayed: measured max 25 LSB at f 12 (n >= 100), 125 at f 16
 *             (n 2048), 6 at f 8; the test enforces min(n, 2^(f/2)).
 *   schlick   Schlick's rational form x / (n - n x + x), one divide (restoring divider, rounded
 *             to nearest, <= 0.5 LSB from the exact rational). Not x^n: equal at x = 0 and 1
 *             with the same slope n at 1, but wider: above x^n everywhere in between, by up to
 *             0.204 of the range (n >= 100), 0.09 at n 2 (the test enforces 0.21).
 * ROM/RAM bits of lut and lut_lerp: (2^k + 1) (f + 1) per material.
 *
 * Cycles: pipelined, one x per clock (multipliers in area); iterative, one shared multiplier:
 * exact and squaring floor(log2 n) + popcount(n) - 1 multiplies (at least 1), lut 1, lut_lerp 1,
 * schlick f + 2 (restoring divider).
 */
#ifndef SPANFX_POWER_H
#define SPANFX_POWER_H

#include <stdint.h>

#include "design.h"

#define SPANFX_POWER_MAX_LUT_BITS 12

typedef enum spanfx_power_method {
    SPANFX_POW_EXACT = 0,
    SPANFX_POW_LUT,
    SPANFX_POW_LUT_LERP,
    SPANFX_POW_SQUARING,
    SPANFX_POW_SCHLICK
} spanfx_power_method;

typedef struct spanfx_power_unit {
    int method;
    int f;        /* power_frac_bits */
    int k;        /* power_lut_bits */
    int n;        /* shininess currently loaded */
    int zeros;    /* the table's leading entries that are 0 (small x, large n) */
    uint32_t table[(1 << SPANFX_POWER_MAX_LUT_BITS) + 1];
} spanfx_power_unit;

void spanfx_power_init(spanfx_power_unit *u, const spanfx_design *d);

/* Loads the unit for shininess n (1..2048): fills the table of lut and lut_lerp. */
void spanfx_power_load(spanfx_power_unit *u, int n);

/* x^n exactly rounded to f bits, by the integer generator (the exact method and the tables). */
int64_t spanfx_power_exact(int64_t x, int f, int n);

/* The methods' datapaths, inline: they run per pixel. */
static inline int64_t spanfx_power_squaring(int64_t x, int f, int n)
{
    int64_t acc = INT64_C(1) << f, base = x;
    for (int m = n; m > 0; m >>= 1) {
        if (m & 1) acc = (acc * base) >> f;
        if (m > 1) base = (base * base) >> f;
    }
    return acc;
}

/* x / (n - n x + x) with x = X 2^-f: Y = X 2^f / (n (2^f - X) + X), rounded to nearest. */
static inline int64_t spanfx_power_schlick(int64_t X, int f, int n)
{
    int64_t den = (int64_t)n * ((INT64_C(1) << f) - X) + X;
    if (den <= 0) return INT64_C(1) << f;
    int64_t num = X << f;
    return (2 * num + den) / (2 * den);
}

static inline int64_t spanfx_power_eval(const spanfx_power_unit *u, int64_t x)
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
    case SPANFX_POW_SQUARING: return spanfx_power_squaring(x, f, u->n);
    default: return spanfx_power_schlick(x, f, u->n);
    }
}


/* Cycles per pixel (initiation interval) for the loaded n. */
int spanfx_power_cycles(const spanfx_power_unit *u, int pipelined);

/* Pipeline depth of the pipelined unit for exponents up to max_n, the RTL's
 * (rtl_model/verilog/spanfx_power.v, measured by tests/test_rtl.py): a stage per bit of the
 * exponent for the square-and-multiply methods, exact one more for its rounding; lut 1 (the
 * table), lut_lerp 2 (the table, the interpolation), schlick 2 (the divide, its rounding). */
int spanfx_power_latency(const spanfx_power_unit *u, int max_n);

#endif
