/* Reciprocal unit: every input code a in [1, 2^16) and a seeded sample of wide inputs at
 * several mantissa widths, against 2^(rf+n-1)/a; error bounds and monotonicity of recip.h. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "../../rtl_model/recip.h"
#include "check.h"

static double err_lsb(const spanfx_recip *r, uint64_t a)
{
    return (double)r->mant - ldexp(1.0, r->shift) / (double)a;
}

/* Relative error bound of the nr method after `it` iterations (recip.h). */
static double nr_bound_lsb(int rf, int k, int it)
{
    double e = ldexp(1.0, -(k + 1)) + ldexp(1.0, -rf);
    for (int i = 0; i < it; i++) e = e * e + 3.0 * ldexp(1.0, -rf);
    return e * ldexp(1.0, rf) + 1.0;
}

static void sweep(int method, int rf, int k, int it, int verbose)
{
    spanfx_design d;
    spanfx_design_set_default(&d);
    d.recip_method = method;
    d.recip_frac_bits = rf;
    d.recip_seed_bits = k;
    d.recip_iterations = it;
    spanfx_recip_unit u;
    spanfx_recip_init(&u, &d);
    double worst = 0.0, bound = method == SPANFX_RECIP_EXACT ? 0.5 : nr_bound_lsb(rf, k, it);
    uint64_t prev = 0;
    int prev_n = 0, mono_bad = 0;
    for (uint64_t a = 1; a < (UINT64_C(1) << 16); a++) {
        spanfx_recip r = spanfx_recip_eval(&u, a, NULL);
        double e = fabs(err_lsb(&r, a));
        if (e > worst) worst = e;
        int n = fx_bitlen(a);
        if (n == prev_n && r.mant > prev) mono_bad++;
        prev = r.mant;
        prev_n = n;
        CHECK(r.mant >= (UINT64_C(1) << (rf - 1)) && r.mant <= (UINT64_C(1) << rf), "range a=%llu",
              (unsigned long long)a);
    }
    for (int s = 0; s < 200000; s++) {
        uint64_t a = check_rand() >> (2 + check_rand() % 60);
        if (a == 0) continue;
        spanfx_recip r = spanfx_recip_eval(&u, a, NULL);
        double e = fabs(err_lsb(&r, a));
        if (e > worst) worst = e;
    }
    if (method == SPANFX_RECIP_EXACT) {
        /* correctly rounded, ties to even: |mant a - 2^shift| <= a / 2, and even at a tie */
        int wrong = 0;
        for (int s = 0; s < 400000; s++) {
            uint64_t a = s < 4096 ? (uint64_t)s + 1 : check_rand() >> (1 + check_rand() % 62);
            if (s % 7 == 0) a = (UINT64_C(1) << (check_rand() % 62)) * (1 + (check_rand() % 3)); /* exact quotients, ties */
            if (a == 0 || a >= (UINT64_C(1) << 62)) continue;
            spanfx_recip r = spanfx_recip_eval(&u, a, NULL);
            const unsigned __int128 p = (unsigned __int128)r.mant * a, t = (unsigned __int128)1 << r.shift;
            const unsigned __int128 dev = p > t ? p - t : t - p;
            wrong += 2 * dev > a || (2 * dev == a && (r.mant & 1u));
        }
        CHECK(wrong == 0, "exact rf %d: %d reciprocals not correctly rounded (ties to even)", rf, wrong);
    }
    CHECK(worst <= bound + 1e-6, "method %d rf %d k %d it %d: max error %.4f LSB > bound %.4f", method, rf, k,
          it, worst, bound);
    if (method == SPANFX_RECIP_EXACT)
        CHECK(mono_bad == 0, "exact rf %d not monotonic (%d)", rf, mono_bad);
    if (verbose)
        printf("  recip %s rf=%2d k=%2d it=%d: max |error| %.4f LSB (bound %.4f), non-monotonic steps %d\n",
               method == SPANFX_RECIP_EXACT ? "exact" : "nr   ", rf, k, it, worst, bound, mono_bad);
}

int main(int argc, char **argv)
{
    int verbose = argc > 1 && strcmp(argv[1], "-v") == 0;
    static const int widths[] = {8, 16, 24, 28};
    for (int w = 0; w < 4; w++) {
        sweep(SPANFX_RECIP_EXACT, widths[w], 6, 0, verbose);
        for (int it = 0; it <= 3; it++) sweep(SPANFX_RECIP_NR, widths[w], widths[w] < 10 ? 4 : 8, it, verbose);
    }
    /* The cycle cost follows the method. */
    spanfx_design d;
    spanfx_design_set_default(&d);
    spanfx_recip_unit u;
    d.recip_frac_bits = 20;
    spanfx_recip_init(&u, &d);
    CHECK(spanfx_recip_cycles(&u) == 22, "exact cycles");
    d.recip_method = SPANFX_RECIP_NR;
    d.recip_iterations = 2;
    spanfx_recip_init(&u, &d);
    CHECK(spanfx_recip_cycles(&u) == 5, "nr cycles");
    return check_report("test_recip");
}
