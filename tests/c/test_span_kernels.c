/* The fit row loop's span kernels (rtl_model/span512.h, span256.h), each on the processor that
 * runs it, against a fragment-at-a-time reading of their contract: random spans of 1 to 41
 * fragments with z and colours in the ranges rows_fit admits (z ties, codes at both ends of the
 * buffer, colours below 0 and above the largest code where the span clamps), every compare
 * function, one or three colour channels, a buffer of codes near the span's so that fragments
 * pass and fail; the pixels the span does not draw stay as they were (the AVX2 kernel rewrites
 * some of them as read, up to the row's end, where the buffers end: make sanitize sees a kernel
 * reach past it). A kernel the processor lacks is reported not run. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "../../rtl_model/span256.h"

#if SPANFX_SPAN512

enum { MAXN = 41, PAST = 8 };

typedef struct span_case {
    int func, clamp, nc, shift, f;
    int64_t n, room, zv, gz, max;
    uint64_t t[3], g[3];
    int32_t prim;
} span_case;

static int64_t rnd_in(int64_t lo, int64_t hi) /* [lo, hi] */
{
    return lo + (int64_t)(check_rand() % (uint64_t)(hi - lo + 1));
}

static int64_t floor_div(int64_t a, int64_t d)
{
    const int64_t q = a / d;
    return (a % d != 0 && (a < 0) != (d < 0)) ? q - 1 : q;
}

/* z / 2^shift rounded to nearest, ties to the even code */
static int64_t round_half_even(int64_t z, int shift)
{
    const int64_t d = INT64_C(1) << shift, q = floor_div(z, d), r = z - q * d;
    return 2 * r > d || (2 * r == d && (q & 1)) ? q + 1 : q;
}

static int passes(int func, int64_t zc, int64_t old)
{
    switch (func) {
    case 0: return zc < old;
    case 1: return zc <= old;
    case 2: return zc > old;
    case 3: return zc >= old;
    default: return 1;
    }
}

/* the sum of fragment k, modulo 2^64 as the adders wrap it */
static int64_t at(uint64_t base, uint64_t step, int64_t k)
{
    const uint64_t v = base + step * (uint64_t)k;
    return v <= INT64_MAX ? (int64_t)v : -(int64_t)(~v) - 1;
}

static span_case make_case(void)
{
    span_case c;
    c.func = (int)rnd_in(0, 4);
    c.clamp = (int)rnd_in(0, 1);
    c.nc = rnd_in(0, 1) ? 3 : 1;
    c.n = rnd_in(1, MAXN);
    c.room = c.n + (rnd_in(0, 1) ? 0 : rnd_in(1, PAST));
    const int zbits = (int)rnd_in(8, 24);
    c.shift = (int)rnd_in(1, 12);
    const int64_t zmax = (INT64_C(1) << zbits) - 1, unit = INT64_C(1) << c.shift;
    /* z from the code range's ends, at whole or half codes now and then (ties) */
    for (;;) {
        const int64_t z0 = rnd_in(0, zmax), z1 = rnd_in(0, zmax);
        c.zv = z0 * unit + (rnd_in(0, 2) == 0 ? unit / 2 : rnd_in(-unit / 2, unit / 2 - 1));
        c.gz = c.n > 1 ? (z1 - z0) * unit / (c.n - 1) : 0;
        if (rnd_in(0, 2) == 0) c.gz = c.gz / unit * unit;
        const int64_t zl = c.zv + (c.n - 1) * c.gz;
        const int64_t lo = -unit / 2, hi = (2 * zmax + 1) * unit / 2;
        if (c.zv >= lo && c.zv < hi && zl >= lo && zl < hi) break;
    }
    const int out_bits = (int)rnd_in(8, 16);
    c.max = (INT64_C(1) << out_bits) - 1;
    c.f = (int)rnd_in(8, 40);
    const int64_t top = (c.max + 1) << c.f; /* t below it: codes up to max */
    for (int k = 0; k < 3; k++) {
        int64_t t0, t1;
        if (c.clamp) { /* beyond both ends of the code range, within |t| < 2^62 */
            const int64_t span = top / 2;
            t0 = rnd_in(-span, top + span);
            t1 = rnd_in(-span, top + span);
        } else {
            t0 = rnd_in(0, top - 1);
            t1 = rnd_in(0, top - 1);
        }
        const int64_t g = c.n > 1 ? (t1 - t0) / (c.n - 1) : 0;
        c.t[k] = (uint64_t)t0;
        c.g[k] = (uint64_t)g;
    }
    c.prim = (int32_t)rnd_in(0, 1 << 20);
    return c;
}

static void check_kernel(int kernel, int cases)
{
    static const char *names[] = {"", "span256", "span512"};
    for (int it = 0; it < cases; it++) {
        const span_case c = make_case();
        span512_steps st;
        spanfx_span512_steps(&st, c.gz, c.g);
        /* the row ends at room: the buffers end there too, so that a kernel reaching past the
         * row's end reads or writes past an allocation (make sanitize) */
        const size_t np = (size_t)c.room;
        int32_t *zb = malloc(np * sizeof *zb), *ids = malloc(np * sizeof *ids), *zb0 = malloc(np * sizeof *zb0),
                *ids0 = malloc(np * sizeof *ids0);
        uint16_t *rgb = malloc(3 * np * sizeof *rgb), *rgb0 = malloc(3 * np * sizeof *rgb0);
        if (!zb || !ids || !zb0 || !ids0 || !rgb || !rgb0) {
            CHECK(0, "out of memory");
            return;
        }
        const int64_t zmax_code = round_half_even(c.zv + (c.n - 1) * c.gz, c.shift);
        for (int64_t k = 0; k < c.room; k++) {
            /* codes near the fragment's own: equal, one either side, or anything */
            const int64_t own = k < c.n ? round_half_even(c.zv + k * c.gz, c.shift) : zmax_code;
            const int64_t pick = rnd_in(0, 4);
            zb0[k] = (int32_t)(pick == 0 ? own : pick == 1 ? own + 1 : pick == 2 ? own - 1 : rnd_in(-1, 1 << 24));
            ids0[k] = (int32_t)rnd_in(-1, 1000);
            for (int ch = 0; ch < 3; ch++) rgb0[3 * k + ch] = (uint16_t)rnd_in(0, 65535);
        }
        memcpy(zb, zb0, np * sizeof *zb);
        memcpy(ids, ids0, np * sizeof *ids);
        memcpy(rgb, rgb0, 3 * np * sizeof *rgb);
        const uint64_t clamped0 = (uint64_t)rnd_in(0, 1000);
        uint64_t clamped = clamped0, passed;
        if (kernel == 2)
            passed = spanfx_span512(c.func, c.clamp, c.nc, c.n, c.zv, &st, c.shift, c.t, c.f, c.max, zb, ids, c.prim,
                                    rgb, &clamped);
        else
            passed = spanfx_span256(c.func, c.clamp, c.nc, c.n, c.room, c.zv, &st, c.shift, c.t, c.f, c.max, zb, ids,
                                    c.prim, rgb, &clamped);
        /* the contract, a fragment at a time */
        uint64_t want_passed = 0, want_clamped = clamped0;
        int bad = 0;
        for (int64_t k = 0; k < c.room; k++) {
            int32_t wz = zb0[k], wi = ids0[k];
            uint16_t wc[3] = {rgb0[3 * k], rgb0[3 * k + 1], rgb0[3 * k + 2]};
            if (k < c.n) {
                const int64_t zc = round_half_even(at((uint64_t)c.zv, (uint64_t)c.gz, k), c.shift);
                int64_t code[3];
                for (int ch = 0; ch < 3; ch++) {
                    const int64_t t = at(c.t[ch], c.g[ch], k);
                    if (!c.clamp) {
                        code[ch] = (int64_t)((uint64_t)t >> c.f); /* 0 <= t < (max + 1) 2^f */
                        continue;
                    }
                    const int64_t r = floor_div(t, INT64_C(1) << c.f);
                    if (ch < c.nc && (r < 0 || r > c.max)) want_clamped++;
                    code[ch] = r < 0 ? 0 : r > c.max ? c.max : r;
                }
                if (passes(c.func, zc, zb0[k])) {
                    wz = (int32_t)zc;
                    wi = c.prim;
                    for (int ch = 0; ch < 3; ch++) wc[ch] = (uint16_t)code[ch];
                    want_passed++;
                }
            }
            bad += zb[k] != wz || ids[k] != wi || memcmp(rgb + 3 * k, wc, sizeof wc) != 0;
        }
        CHECK(bad == 0 && passed == want_passed && clamped == want_clamped,
              "%s case %d (n %lld, room %lld, func %d, clamp %d, nc %d, shift %d, f %d): %d pixels differ, passed "
              "%llu want %llu, clamped %llu want %llu",
              names[kernel], it, (long long)c.n, (long long)c.room, c.func, c.clamp, c.nc, c.shift, c.f, bad,
              (unsigned long long)passed, (unsigned long long)want_passed, (unsigned long long)clamped,
              (unsigned long long)want_clamped);
        free(zb);
        free(ids);
        free(zb0);
        free(ids0);
        free(rgb);
        free(rgb0);
    }
}

int main(void)
{
    if (spanfx_span512_usable())
        check_kernel(2, 40000);
    else
        printf("test_span_kernels: span512 not run (the processor lacks AVX-512 F/BW/VL/DQ or BMI2)\n");
    if (spanfx_span256_usable())
        check_kernel(1, 40000);
    else
        printf("test_span_kernels: span256 not run (the processor lacks AVX2)\n");
    return check_report("test_span_kernels");
}

#else
int main(void)
{
    printf("test_span_kernels: this build has no span kernels (not x86-64 gcc/clang, or SPANFX_PORTABLE)\n");
    return check_report("test_span_kernels");
}
#endif
