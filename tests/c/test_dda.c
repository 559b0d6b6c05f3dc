/* Span DDA: the sequential adder equals the closed form c0 + k dc (mod 2^w) at many widths and
 * random operands; wrap events equal a brute-force count of out-of-range unwrapped values. */
#include <stdint.h>

#include "../../rtl_model/quant.h"
#include "../../rtl_model/spandda.h"
#include "check.h"

static int64_t vals[5000];

/* Codes of the fused span (spanfx_quant_span) that differ from the adder's values (left in vals)
 * quantised one by one, written with `stride`; the saturation counts of both into *s1, *s2. */
static int fused_vs_split(const spanfx_quant_unit *q, int64_t c, int64_t g, int64_t n, fx_fmt r, int stride,
                          uint64_t *s1, uint64_t *s2)
{
    static uint16_t fused[15000], split[15000];
    spanfx_quant_span(q, c, g, n, r, fused, stride, s1);
    spanfx_span_run(c, g, n, r, vals);
    spanfx_quant_run(q, vals, n, split, stride, s2);
    int bad = 0;
    for (int64_t k = 0; k < n; k++) bad += fused[k * stride] != split[k * stride];
    return bad;
}

int main(void)
{
    for (int trial = 0; trial < 3000; trial++) {
        int ib = 1 + (int)(check_rand() % 4), fb = 4 + (int)(check_rand() % 29);
        fx_fmt r = fx_sq(ib, fb);
        int w = fx_width(r);
        int64_t c = fx_wrap((int64_t)(check_rand() >> 2), r);
        /* Small steps most of the time (realistic gradients), full-range ones sometimes. */
        int64_t g = trial % 3 ? fx_wrap((int64_t)(check_rand() >> 2), r) >> (w / 2)
                              : fx_wrap((int64_t)(check_rand() >> 2), r);
        int64_t n = 1 + (int64_t)(check_rand() % 5000);
        spanfx_span_run(c, g, n, r, vals);
        /* closed form at random k, and the sequential adder by hand at all k */
        int64_t acc = c;
        int bad_seq = 0, bad_closed = 0;
        uint64_t wraps = 0;
        for (int64_t k = 0; k < n; k++) {
            if (vals[k] != acc) bad_seq++;
            if (vals[k] != fx_add_wrap(c, fx_mul_wrap(g, k, r), r)) bad_closed++;
            int64_t unwrapped = c + k * g;
            if (unwrapped > fx_max(r) || unwrapped < fx_min(r)) wraps++;
            acc = fx_add_wrap(acc, g, r);
        }
        CHECK(bad_seq == 0 && bad_closed == 0, "w=%d n=%lld: %d sequential, %d closed-form mismatches", w,
              (long long)n, bad_seq, bad_closed);
        CHECK(spanfx_span_wraps(c, g, n, r) == wraps, "w=%d c=%lld g=%lld n=%lld: wraps %llu vs %llu", w,
              (long long)c, (long long)g, (long long)n, (unsigned long long)spanfx_span_wraps(c, g, n, r),
              (unsigned long long)wraps);
    }
    /* A hand case: 8-bit register, 120 + 3k wraps at k = 3 (129 > 127). */
    fx_fmt r8 = fx_sq(3, 4);
    spanfx_span_run(120, 3, 5, r8, vals);
    CHECK(vals[2] == 126 && vals[3] == -127 && vals[4] == -124, "hand wrap %lld %lld", (long long)vals[3],
          (long long)vals[4]);
    CHECK(spanfx_span_wraps(120, 3, 5, r8) == 2, "hand wrap count");
    CHECK(spanfx_span_wraps(-120, -3, 5, r8) == 2, "hand wrap count negative");
    /* the register's edges exactly: ending on 127 or -128 fits, one step beyond does not */
    CHECK(spanfx_span_wraps(121, 3, 3, r8) == 0 && spanfx_span_wraps(122, 3, 3, r8) == 1, "last value 127, 128");
    CHECK(spanfx_span_wraps(-122, -3, 3, r8) == 0 && spanfx_span_wraps(-123, -3, 3, r8) == 1, "last value -128, -129");
    CHECK(spanfx_span_wraps(127, 1, 2, r8) == 1 && spanfx_span_wraps(-128, -1, 2, r8) == 1, "one past either end");
    /* The fused adder + quantiser equals the adder followed by the quantiser, bit for bit, with
     * the same saturation count, in every rounding mode and at several widths; many of these
     * spans wrap (a quarter), and those take the sequential loop rather than the closed form. */
    int wrapping = 0;
    for (int trial = 0; trial < 600; trial++) {
        int ib = 1 + (int)(check_rand() % 8), fb = 4 + (int)(check_rand() % 29);
        fx_fmt r = fx_sq(ib, fb);
        int64_t c = fx_wrap((int64_t)(check_rand() >> 2), r) >> (check_rand() % 4);
        int64_t g = fx_wrap((int64_t)(check_rand() >> 2), r) >> (fb / 2 + (int)(check_rand() % 8));
        int64_t n = 1 + (int64_t)(check_rand() % 4000);
        spanfx_quant_unit q;
        static const int obs[4] = {8, 10, 12, 16};
        spanfx_quant_init(&q, fb, obs[trial % 4], (fx_round)(trial % 3));
        uint64_t s1 = 0, s2 = 0;
        const int bad = fused_vs_split(&q, c, g, n, r, 1, &s1, &s2);
        wrapping += spanfx_span_wraps(c, g, n, r) > 0;
        CHECK(bad == 0 && s1 == s2, "fused span: %d codes differ, saturations %llu vs %llu (mode %d)", bad,
              (unsigned long long)s1, (unsigned long long)s2, trial % 3);
    }
    CHECK(wrapping > 100, "%d of 600 random spans wrap", wrapping);
    /* The same on spans that never wrap (the quantiser's closed form, quant.c), aimed at its edges:
     * values from below 0 to above 1 so that both clamps and the linear middle occur, rising,
     * falling and flat, narrow fractions so that rounding ties are frequent, spans from 1 pixel. */
    int linear = 0, both_clamps = 0, ties = 0;
    for (int trial = 0; trial < 6000; trial++) {
        int ib = 1 + (int)(check_rand() % 4), fb = 4 + (int)(check_rand() % (trial % 2 ? 5 : 29));
        fx_fmt r = fx_sq(ib, fb);
        const int64_t one = INT64_C(1) << fb;
        int64_t n = 1 + (int64_t)(check_rand() % (trial % 5 ? 600 : 4000));
        int64_t c = (int64_t)(check_rand() % (uint64_t)(3 * one)) - one;
        int64_t span = (int64_t)(check_rand() % (uint64_t)(6 * one)) - 3 * one; /* total change */
        int64_t g = trial % 7 == 0 ? 0 : span / n;
        if (c + (n - 1) * g > fx_max(r) || c + (n - 1) * g < fx_min(r) || c > fx_max(r) || c < fx_min(r)) continue;
        linear++;
        spanfx_quant_unit q;
        static const int obs[4] = {8, 10, 12, 16};
        spanfx_quant_init(&q, fb, obs[trial % 4], (fx_round)(trial % 3));
        uint64_t s1 = 0, s2 = 0;
        const int bad = fused_vs_split(&q, c, g, n, r, 3, &s1, &s2);
        int lo = 0, hi = 0;
        for (int64_t k = 0; k < n; k++) {
            lo |= vals[k] < 0;
            hi |= vals[k] > one;
            const int64_t t = vals[k] * q.max_code;
            ties += fb > 1 && (t & (one - 1)) == one / 2;
        }
        both_clamps += lo && hi;
        CHECK(bad == 0 && s1 == s2, "linear span c=%lld g=%lld n=%lld f=%d out %d mode %d: %d codes differ, "
              "saturations %llu vs %llu", (long long)c, (long long)g, (long long)n, fb, obs[trial % 4], trial % 3,
              bad, (unsigned long long)s1, (unsigned long long)s2);
    }
    CHECK(linear > 4000 && both_clamps > 100 && ties > 1000, "linear spans %d, with both clamps %d, ties %d", linear,
          both_clamps, ties);
    return check_report("test_dda");
}
