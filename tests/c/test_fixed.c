/* Fixed-point primitives: rounding modes on exact dyadic cases, narrowing with saturation and
 * wrap counting, shifts of negative values, wide products, the output quantiser. */
#include <stdint.h>

#include "../../rtl_model/fixed.h"
#include "../../rtl_model/quant.h"
#include "check.h"

static void test_shr_dyadic(void)
{
    /* v / 4 for v = -7..7 in each mode; ties at +-2 (0.5), +-6 (1.5). */
    static const int64_t trunc[] = {-2, -2, -2, -1, -1, -1, -1, 0, 0, 0, 0, 1, 1, 1, 1};
    static const int64_t half_up[] = {-2, -1, -1, -1, -1, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2};
    static const int64_t half_even[] = {-2, -2, -1, -1, -1, 0, 0, 0, 0, 0, 1, 1, 1, 2, 2};
    for (int64_t v = -7; v <= 7; v++) {
        CHECK(fx_shr(v, 2, FX_TRUNC) == trunc[v + 7], "trunc %lld/4", (long long)v);
        CHECK(fx_shr(v, 2, FX_HALF_UP) == half_up[v + 7], "half_up %lld/4 -> %lld", (long long)v,
              (long long)fx_shr(v, 2, FX_HALF_UP));
        CHECK(fx_shr(v, 2, FX_HALF_EVEN) == half_even[v + 7], "half_even %lld/4 -> %lld", (long long)v,
              (long long)fx_shr(v, 2, FX_HALF_EVEN));
    }
    /* -2.5 -> half_even -2, half_up -2, trunc -3; 2.5 -> 2, 3, 2. */
    CHECK(fx_shr(-5, 1, FX_HALF_EVEN) == -2, "-2.5 even");
    CHECK(fx_shr(-5, 1, FX_HALF_UP) == -2, "-2.5 up");
    CHECK(fx_shr(-5, 1, FX_TRUNC) == -3, "-2.5 trunc");
    CHECK(fx_shr(5, 1, FX_HALF_EVEN) == 2, "2.5 even");
    CHECK(fx_shr(5, 1, FX_HALF_UP) == 3, "2.5 up");
    /* Against a brute-force rounding on a grid of values and shifts. */
    for (int n = 1; n < 12; n++) {
        for (int64_t v = -5000; v <= 5000; v++) {
            int64_t den = INT64_C(1) << n;
            int64_t fl = v >= 0 ? v / den : -((-v + den - 1) / den);
            double fr = (double)(v - fl * den) / (double)den;
            int64_t up = fr >= 0.5 ? fl + 1 : fl;
            int64_t even = fr > 0.5 || (fr == 0.5 && (fl & 1)) ? fl + 1 : fl;
            CHECK(fx_shr(v, n, FX_TRUNC) == fl, "floor %lld>>%d", (long long)v, n);
            CHECK(fx_shr(v, n, FX_HALF_UP) == up, "up %lld>>%d", (long long)v, n);
            CHECK(fx_shr(v, n, FX_HALF_EVEN) == even, "even %lld>>%d", (long long)v, n);
        }
    }
    /* Large magnitudes up to the precondition |v| < 2^62, every shift, an integer reference. */
    for (int trial = 0; trial < 20000; trial++) {
        const int n = 1 + trial % 61;
        int64_t v = (int64_t)(check_rand() >> 2) >> (trial % 40);
        if (trial & 1) v = -v;
        const int64_t den = INT64_C(1) << n;
        const int64_t fl = v >= 0 ? v / den : -((-v + den - 1) / den);
        const int64_t rem = v - fl * den; /* in [0, den) */
        const int64_t up = rem >= den / 2 ? fl + 1 : fl;
        const int64_t even = rem > den / 2 || (rem == den / 2 && (fl & 1)) ? fl + 1 : fl;
        CHECK(fx_shr(v, n, FX_TRUNC) == fl && fx_shr(v, n, FX_HALF_UP) == up && fx_shr(v, n, FX_HALF_EVEN) == even,
              "large %lld>>%d", (long long)v, n);
        /* the tie itself, which random values rarely hit */
        const int64_t tie = fl * den + den / 2;
        CHECK(fx_shr(tie, n, FX_HALF_UP) == fl + 1 && fx_shr(tie, n, FX_HALF_EVEN) == fl + (fl & 1),
              "tie %lld>>%d", (long long)tie, n);
    }
}

static void test_floor_shr_negative(void)
{
    CHECK(fx_floor_shr(-1, 1) == -1, "-1>>1");
    CHECK(fx_floor_shr(-1, 63) == -1, "-1>>63");
    CHECK(fx_floor_shr(INT64_MIN, 63) == -1, "min>>63");
    CHECK(fx_floor_shr(INT64_MIN, 1) == INT64_MIN / 2, "min>>1");
    CHECK(fx_floor_shr(-9, 2) == -3, "-9>>2");
    CHECK(fx_floor_shr(9, 2) == 2, "9>>2");
    CHECK(fx_div_floor(-7, 2) == -4 && fx_div_ceil(-7, 2) == -3, "div -7/2");
    CHECK(fx_div_floor(7, 2) == 3 && fx_div_ceil(7, 2) == 4, "div 7/2");
    CHECK(fx_div_floor(-8, 2) == -4 && fx_div_ceil(-8, 2) == -4, "div -8/2");
}

static void test_narrow(void)
{
    fx_fmt s4 = fx_sq(1, 2); /* sQ1.2: -8..7 codes, i.e. -2.0 .. 1.75 */
    uint64_t ev = 0;
    CHECK(fx_narrow(7, 0, s4, FX_TRUNC, FX_SAT, &ev) == 7 && ev == 0, "fits");
    CHECK(fx_narrow(8, 0, s4, FX_TRUNC, FX_SAT, &ev) == 7 && ev == 1, "saturate high");
    CHECK(fx_narrow(-9, 0, s4, FX_TRUNC, FX_SAT, &ev) == -8 && ev == 2, "saturate low");
    CHECK(fx_narrow(8, 0, s4, FX_TRUNC, FX_WRAP, &ev) == -8 && ev == 3, "wrap high");
    CHECK(fx_narrow(-9, 0, s4, FX_TRUNC, FX_WRAP, &ev) == 7 && ev == 4, "wrap low");
    /* 29/4 = 7.25 -> rounded 7 fits; 30/4 = 7.5 half_up -> 8 saturates */
    CHECK(fx_narrow(29, 2, s4, FX_HALF_UP, FX_SAT, &ev) == 7 && ev == 4, "round then fit");
    CHECK(fx_narrow(30, 2, s4, FX_HALF_UP, FX_SAT, &ev) == 7 && ev == 5, "round then saturate");
    CHECK(fx_narrow(30, 2, s4, FX_HALF_EVEN, FX_SAT, &ev) == 7 && ev == 6, "7.5 to even is 8, which saturates");
    /* left shifts */
    CHECK(fx_narrow(3, -1, s4, FX_TRUNC, FX_SAT, &ev) == 6 && ev == 6, "shl fits");
    CHECK(fx_narrow(4, -1, s4, FX_TRUNC, FX_SAT, &ev) == 7 && ev == 7, "shl saturates");
    CHECK(fx_narrow(-4, -1, s4, FX_TRUNC, FX_SAT, &ev) == -8 && ev == 7, "shl to min fits");
    CHECK(fx_narrow(-5, -1, s4, FX_TRUNC, FX_SAT, &ev) == -8 && ev == 8, "shl below min saturates");
    CHECK(fx_narrow(4, -1, s4, FX_TRUNC, FX_WRAP, &ev) == -8 && ev == 9, "shl wraps");
    fx_fmt u8 = fx_uq(0, 8);
    CHECK(fx_narrow(-1, 0, u8, FX_TRUNC, FX_SAT, &ev) == 0 && ev == 10, "unsigned low");
    CHECK(fx_narrow(256, 0, u8, FX_TRUNC, FX_WRAP, &ev) == 0 && ev == 11, "unsigned wrap");
    CHECK(fx_narrow(1, 0, u8, FX_TRUNC, FX_SAT, NULL) == 1, "null counter");
}

static void test_wrap_ops(void)
{
    fx_fmt r = fx_sq(3, 4); /* 8 bits */
    CHECK(fx_add_wrap(127, 1, r) == -128, "add wraps");
    CHECK(fx_add_wrap(-128, -1, r) == 127, "add wraps low");
    CHECK(fx_mul_wrap(-3, 100, r) == fx_wrap(-300, r), "mul wraps");
    CHECK(fx_wrap(-300, r) == -44, "-300 mod 256 -> -44");
    CHECK(fx_u2s(UINT64_MAX) == -1, "u2s");
}

/* The 128-bit integer versions of the wide product and rounding against the 64-bit word
 * versions, which any compiler builds: random operands of every size, every shift and mode. */
static void test_wide_versions_agree(void)
{
    int bad = 0;
    for (int s = 0; s < 300000; s++) {
        const uint64_t a = check_rand() >> (check_rand() % 64), b = check_rand() >> (check_rand() % 64);
        const fx_u128 p = fx_mul_u64(a, b), q = fx_mul_u64_words(a, b);
        bad += p.hi != q.hi || p.lo != q.lo;
        fx_u128 m = {check_rand() >> (check_rand() % 64), check_rand() >> (check_rand() % 64)};
        if (s % 5 == 0) m = p;
        const int n = (int)(check_rand() % 128);
        for (int r = FX_TRUNC; r <= FX_HALF_EVEN; r++) {
            int b1 = -1, b2 = -2;
            const uint64_t g1 = fx_shr_mag(m, n, (fx_round)r, &b1), g2 = fx_shr_mag_words(m, n, (fx_round)r, &b2);
            bad += g1 != g2 || b1 != b2;
        }
    }
    CHECK(bad == 0, "%d wide products or roundings differ between the two versions", bad);
}

static void test_mul128(void)
{
    fx_u128 p = fx_mul_u64(UINT64_MAX, UINT64_MAX);
    CHECK(p.hi == UINT64_MAX - 1 && p.lo == 1, "max*max");
    p = fx_mul_u64(UINT64_C(1) << 40, UINT64_C(3) << 30);
    CHECK(p.hi == 3 * 64 && p.lo == 0, "2^40 * 3*2^30");
    int big;
    /* 2^70 + 2^5 + 2^4 (0.75 below bit 6) shifted by 6 */
    fx_u128 m = {64, 48};
    CHECK(fx_shr_mag(m, 6, FX_TRUNC, &big) == (UINT64_C(1) << 62) - 1u && big == 1, "too big saturates to 2^62-1");
    fx_u128 small = {0, 48 + 64};  /* 112 / 64 = 1.75 */
    CHECK(fx_shr_mag(small, 6, FX_TRUNC, &big) == 1 && !big, "trunc 1.75");
    CHECK(fx_shr_mag(small, 6, FX_HALF_UP, &big) == 2, "up 1.75");
    fx_u128 tie = {0, 96};  /* 1.5 */
    CHECK(fx_shr_mag(tie, 6, FX_HALF_EVEN, &big) == 2, "even 1.5");
    fx_u128 tie2 = {0, 160}; /* 2.5 */
    CHECK(fx_shr_mag(tie2, 6, FX_HALF_EVEN, &big) == 2, "even 2.5");
    CHECK(fx_shr_mag(tie2, 6, FX_HALF_UP, &big) == 3, "up 2.5");
    fx_u128 wide = {1, 0};  /* 2^64 >> 70 = 2^-6 -> 0; >> 64 = 1 */
    CHECK(fx_shr_mag(wide, 64, FX_TRUNC, &big) == 1, "2^64>>64");
    CHECK(fx_shr_mag(wide, 65, FX_HALF_EVEN, &big) == 0, "0.5 even -> 0");
    CHECK(fx_shr_mag(wide, 65, FX_HALF_UP, &big) == 1, "0.5 up -> 1");
    fx_u128 wide2 = {3, 1};  /* (3*2^64 + 1) >> 65 = 1.5 + tiny -> sticky rounds up */
    CHECK(fx_shr_mag(wide2, 65, FX_HALF_EVEN, &big) == 2, "sticky");
}

static void test_quant(void)
{
    spanfx_quant_unit q;
    spanfx_quant_init(&q, 8, 8, FX_HALF_UP); /* input sQx.8, output 8-bit unorm */
    int64_t v[6] = {0, 256, 128, -5, 300, 1};
    uint16_t out[6];
    uint64_t sat = 0;
    spanfx_quant_run(&q, v, 6, out, 1, &sat);
    CHECK(out[0] == 0 && out[1] == 255, "ends");
    CHECK(out[2] == 128, "0.5 * 255 = 127.5 -> half up 128 (got %u)", out[2]);
    CHECK(out[3] == 0 && out[4] == 255 && sat == 2, "saturation counted (%llu)", (unsigned long long)sat);
    CHECK(out[5] == 1, "1/256*255 = 0.996 -> 1");
    spanfx_quant_init(&q, 8, 8, FX_HALF_EVEN);
    spanfx_quant_run(&q, v, 3, out, 1, &sat);
    CHECK(out[2] == 128, "127.5 -> even 128");
    spanfx_quant_init(&q, 8, 8, FX_TRUNC);
    spanfx_quant_run(&q, v, 3, out, 1, &sat);
    CHECK(out[2] == 127 && out[1] == 255, "trunc");
    spanfx_quant_init(&q, 20, 16, FX_HALF_EVEN);
    int64_t w[1] = {1 << 20};
    spanfx_quant_run(&q, w, 1, out, 1, &sat);
    CHECK(out[0] == 65535, "16-bit one");
}

/* Why out_round has no half_even (docs/design.md): the quantiser's codes under half_up and
 * half_even agree for every register value of [0, 1] at every output width of the design (8 to
 * 16 bits) and input fraction bits 4 to 16, every code walked, and 2 to 7 bits too; at 1 bit they
 * part at v = 1/2 (0.5 -> 1 or 0), which shows the walk would see a difference. */
static void test_quant_half_modes(void)
{
    enum { N = 4096 };
    static int64_t v[N];
    static uint16_t a[N], b[N];
    uint64_t sat = 0;
    for (int f = 4; f <= 16; f++) {
        const int64_t one = INT64_C(1) << f;
        for (int n = 1; n <= 16; n++) {
            spanfx_quant_unit up, even;
            spanfx_quant_init(&up, f, n, FX_HALF_UP);
            spanfx_quant_init(&even, f, n, FX_HALF_EVEN);
            int64_t differ = 0;
            for (int64_t k0 = 0; k0 <= one; k0 += N) {
                const int64_t m = one + 1 - k0 < N ? one + 1 - k0 : N;
                for (int64_t k = 0; k < m; k++) v[k] = k0 + k;
                spanfx_quant_run(&up, v, m, a, 1, &sat);
                spanfx_quant_run(&even, v, m, b, 1, &sat);
                for (int64_t k = 0; k < m; k++) differ += a[k] != b[k];
            }
            if (n == 1)
                CHECK(differ == 1, "f %d: at 1 bit the modes part at 1/2 only (%lld codes differ)", f, (long long)differ);
            else
                CHECK(differ == 0, "f %d n %d: half_up and half_even differ at %lld codes", f, n, (long long)differ);
        }
    }
}

/* fx_narrow_events against fx_narrow value by value: random formats, shifts either way, every
 * mode, blocks that fit, that have one value outside or many, and empty ones; the bounds are the
 * block's extremes or wider */
static void test_narrow_events(void)
{
    enum { M = 300 };
    static int64_t v[M];
    int bad = 0, blocks_with_events = 0;
    for (int trial = 0; trial < 4000; trial++) {
        const int is_signed = (int)(check_rand() % 2), frac = (int)(check_rand() % 20);
        const int ib = (int)(check_rand() % 6) + (is_signed ? 0 : 1);
        const fx_fmt f = is_signed ? fx_sq(ib, frac) : fx_uq(ib, frac);
        const int shift = (int)(check_rand() % 24) - 4;
        const fx_round rnd = (fx_round)(check_rand() % 3);
        const fx_ovf ovf = (fx_ovf)(check_rand() % 2);
        const int m = (int)(check_rand() % (M + 1));
        /* values within the format's range at the input scale, or a few times beyond */
        const int64_t scale = INT64_C(1) << (shift >= 0 ? shift : 0), down = INT64_C(1) << (shift < 0 ? -shift : 0);
        const int64_t span = (fx_max(f) - fx_min(f) + 1) * scale / down, lo0 = fx_min(f) * scale / down;
        const int64_t w = span > 1 ? span - 1 : 1;
        const int kind = trial % 3;
        int64_t lo = INT64_MAX, hi = INT64_MIN;
        for (int k = 0; k < m; k++) {
            v[k] = lo0 + (int64_t)(check_rand() % (unsigned long long)w);
            if (kind == 2) v[k] += (int64_t)(check_rand() % (unsigned long long)(3 * w)) - w;
        }
        if (kind == 1 && m > 0) v[check_rand() % (unsigned long long)m] += (check_rand() % 2 ? 3 : -3) * (span + 1);
        for (int k = 0; k < m; k++) {
            lo = v[k] < lo ? v[k] : lo;
            hi = v[k] > hi ? v[k] : hi;
        }
        if (trial % 2 && m > 0) { /* wider bounds than the extremes */
            lo -= (int64_t)(check_rand() % (unsigned long long)w);
            hi += (int64_t)(check_rand() % (unsigned long long)w);
        }
        uint64_t ev = 0;
        for (int k = 0; k < m; k++) (void)fx_narrow(v[k], shift, f, rnd, ovf, &ev);
        bad += fx_narrow_events(v, m, lo, hi, shift, f, rnd, ovf) != ev;
        blocks_with_events += ev > 0;
    }
    CHECK(bad == 0, "fx_narrow_events = fx_narrow per value (%d mismatches)", bad);
    CHECK(blocks_with_events > 1000, "blocks with events (%d)", blocks_with_events);
}

int main(void)
{
    test_shr_dyadic();
    test_floor_shr_negative();
    test_narrow();
    test_narrow_events();
    test_wrap_ops();
    test_mul128();
    test_wide_versions_agree();
    test_quant();
    test_quant_half_modes();
    return check_report("test_fixed");
}
