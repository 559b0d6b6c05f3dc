/* Specular power unit: every input code x at several widths and exponents against x^n in
 * double, checking the bounds and directions stated in power.h and monotonicity. `-v` prints
 * the measured figures. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "../../rtl_model/power.h"
#include "check.h"

static const char *const names[] = {"exact", "lut", "lut_lerp", "squaring", "schlick"};

int main(int argc, char **argv)
{
    int verbose = argc > 1 && strcmp(argv[1], "-v") == 0;
    static const int fs[] = {8, 12, 16}, ns[] = {1, 2, 3, 8, 32, 100, 128, 1024, 2048};
    for (int a = 0; a < 3; a++)
        for (int method = 0; method < 5; method++)
            for (int b = 0; b < 9; b++) {
                const int f = fs[a], n = ns[b], k = f >= 12 ? 8 : 6;
                spanfx_design d;
                spanfx_design_set_default(&d);
                d.power_method = method;
                d.power_frac_bits = f;
                d.power_lut_bits = k;
                spanfx_power_unit u;
                spanfx_power_init(&u, &d);
                spanfx_power_load(&u, n);
                const double one = ldexp(1.0, f);
                double worst = 0.0, below = 0.0, above = 0.0, own = 0.0;
                int64_t prev = -1;
                int nonmono = 0;
                for (int64_t x = 0; x <= (INT64_C(1) << f); x++) {
                    int64_t y = spanfx_power_eval(&u, x);
                    if (y < prev) nonmono++;
                    prev = y;
                    double xv = (double)x / one, want = pow(xv, n) * one;
                    double e = (double)y - want;
                    worst = fmax(worst, fabs(e));
                    below = fmin(below, e);
                    above = fmax(above, e);
                    if (method == SPANFX_POW_SCHLICK) {
                        double r = xv / ((double)n - (double)n * xv + xv) * one;
                        own = fmax(own, fabs((double)y - r));
                    }
                    CHECK(y >= 0 && y <= (INT64_C(1) << f), "%s f %d n %d: y(%lld) = %lld out of range", names[method], f,
                          n, (long long)x, (long long)y);
                }
                CHECK(nonmono == 0, "%s f %d n %d: %d decreases", names[method], f, n, nonmono);
                double bound;
                switch (method) {
                case SPANFX_POW_EXACT: bound = 0.5 + 1e-6; break;
                case SPANFX_POW_LUT: bound = fmin(n * ldexp(1.0, -(k + 1)), 1.0) * one + 0.5; break;
                case SPANFX_POW_LUT_LERP: bound = fmin(n * (n - 1) / 8.0 * ldexp(1.0, -2 * k), 1.0) * one + 1.5; break;
                case SPANFX_POW_SQUARING: bound = fmin((double)n, ldexp(1.0, f / 2)); break;
                default: bound = 0.21 * one; break;
                }
                CHECK(worst <= bound, "%s f %d n %d: max error %.4g LSB > %.4g", names[method], f, n, worst, bound);
                if (method == SPANFX_POW_SQUARING) CHECK(above <= 0.0, "squaring f %d n %d errs upward %.3g", f, n, above);
                if (method == SPANFX_POW_LUT_LERP)
                    CHECK(below >= -1.5, "lut_lerp f %d n %d below the curve by %.3g", f, n, below);
                if (method == SPANFX_POW_SCHLICK) CHECK(own <= 0.5 + 1e-9, "schlick rounding %.4g", own);
                if (verbose)
                    printf("  %-8s f=%2d n=%4d k=%d: max |error| %10.4f LSB (%+.4f .. %+.4f), bound %.4f\n", names[method],
                           f, n, k, worst, below, above, bound);
            }
    /* cycle counts of the iterative units */
    spanfx_design d;
    spanfx_design_set_default(&d);
    d.power_method = SPANFX_POW_SQUARING;
    spanfx_power_unit u;
    spanfx_power_init(&u, &d);
    spanfx_power_load(&u, 32);
    CHECK(spanfx_power_cycles(&u, 0) == 5 && spanfx_power_cycles(&u, 1) == 1, "squaring n=32: 5 multiplies");
    spanfx_power_load(&u, 100);  /* 1100100b: 6 squarings + 2 multiplies */
    CHECK(spanfx_power_cycles(&u, 0) == 8, "squaring n=100: %d", spanfx_power_cycles(&u, 0));
    return check_report("test_power");
}
