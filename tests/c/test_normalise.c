/* Normaliser: every input code of N.N at several widths against 1/sqrt(s) in double, checking
 * the bounds stated in normalise.h and monotonicity; the vector path on random normals and
 * the degenerate input. `test_normalise -v` prints the measured figures. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "../../rtl_model/normalise.h"
#include "check.h"

static int verbose;

static spanfx_design design_for(int method, int fs, int fr, int k, int it)
{
    spanfx_design d;
    spanfx_design_set_default(&d);
    d.norm_method = method;
    d.norm_sq_frac_bits = fs;
    d.norm_frac_bits = fr;
    d.norm_lut_bits = k;
    d.norm_nr_iterations = it;
    return d;
}

/* Bound in LSB of the mantissa (2^-fr relative to 2^e) for the table methods. */
static double table_bound(int method, int fr, int k, int it)
{
    double lsb = ldexp(1.0, fr);
    if (method == SPANFX_NORM_LUT) return ldexp(1.0, fr - k + 1) + 0.5;
    if (method == SPANFX_NORM_LUT_LERP) return 3.0 * ldexp(1.0, fr - 2 * k) + 1.5;
    /* lut_nr: relative error of the seed, then e <- 1.5 e^2 + 3 LSB per step */
    double e = ldexp(1.0, -k) + 0.5 / lsb;
    for (int i = 0; i < it; i++) e = 1.5 * e * e + 1.0 / lsb;
    return e * 2.0 * lsb + 1.0;
}

static const char *const names[] = {"exact", "none", "taylor1", "taylor2", "lut", "lut_lerp", "lut_nr"};

static void sweep(int method, int fs, int fr, int k, int it)
{
    spanfx_design d = design_for(method, fs, fr, k, it);
    spanfx_norm_unit u;
    spanfx_norm_init(&u, &d);
    const uint64_t codes = UINT64_C(4) << fs;
    const int table = method >= SPANFX_NORM_LUT;
    /* series methods: value error over s in [1/2, 1]; tables: mantissa LSB over (0, 4) */
    double worst = 0.0, worst_below = 0.0, worst_above = 0.0, prev = INFINITY, rise = 0.0;
    int nonmono = 0;
    for (uint64_t S = 1; S < codes; S++) {
        double s = ldexp((double)S, -fs);
        uint64_t R;
        int e;
        spanfx_norm_rsqrt(&u, S, &R, &e);
        double r = ldexp((double)R, e - fr), exact = 1.0 / sqrt(s);
        /* monotonic over the domain an interpolated unit normal reaches (s <= 3/2; taylor2's
         * parabola turns at s = 5/3) */
        if (r > prev && s <= 1.5) {
            nonmono++;
            rise = fmax(rise, (r - prev) * ldexp(1.0, fr - e));
        }
        prev = r;
        double err;
        if (table) {
            err = (r - exact) * ldexp(1.0, fr - e);
        } else {
            if (s < 0.5 || s > 1.0) continue;
            err = r - exact;
        }
        if (fabs(err) > worst) worst = fabs(err);
        if (err < worst_below) worst_below = err;
        if (err > worst_above) worst_above = err;
    }
    if (method == SPANFX_NORM_LUT_NR && it > 0) {
        /* At a seed interval boundary the seed error jumps between two unequal values e_L, e_R;
         * the step leaves -1.5 e^2, so r can rise by 1.5 |e_L^2 - e_R^2| <= 3 e^2 (relative),
         * e the error before the last step; 1 LSB of truncation once converged. */
        double e = ldexp(1.0, -k) + 0.5 * ldexp(1.0, -fr);
        for (int i = 0; i < it - 1; i++) e = 1.5 * e * e + ldexp(1.0, -fr);
        double rise_bound = 1.0 + 3.0 * e * e * ldexp(1.0, fr + 1);
        CHECK(rise <= rise_bound, "lut_nr fs %d fr %d k %d it %d: rises by %.3g LSB > %.3g", fs, fr, k, it, rise,
              rise_bound);
    } else if (method == SPANFX_NORM_TAYLOR2) {
        CHECK(rise <= 1.0, "taylor2 fs %d fr %d: rises by %.3g LSB", fs, fr, rise);
    } else
        CHECK(nonmono == 0, "%s fs %d fr %d k %d it %d: %d increases", names[method], fs, fr, k, it, nonmono);
    double bound;
    switch (method) {
    case SPANFX_NORM_NONE: bound = 1.0 / sqrt(0.5) - 1.0 + 1e-12; break;
    case SPANFX_NORM_TAYLOR1: bound = 0.1643 + ldexp(1.0, 1 - fr); break;
    case SPANFX_NORM_TAYLOR2: bound = 0.0705 + ldexp(1.0, 2 - fr); break;
    default: bound = table_bound(method, fr, k, it);
    }
    CHECK(worst <= bound, "%s fs %d fr %d k %d it %d: max error %.5g > bound %.5g", names[method], fs, fr, k, it,
          worst, bound);
    if (method == SPANFX_NORM_NONE || method == SPANFX_NORM_TAYLOR1 || method == SPANFX_NORM_TAYLOR2)
        CHECK(worst_above <= ldexp(1.0, 1 - fr), "%s must err downward (%.3g above)", names[method], worst_above);
    if (method == SPANFX_NORM_LUT_LERP)
        CHECK(worst_below >= -1.5, "lut_lerp must err upward beyond rounding (%.3g below)", worst_below);
    if (verbose)
        printf("  %-8s fs=%2d fr=%2d k=%2d it=%d: max |error| %9.5f %s (range %+.5f .. %+.5f), bound %.5f\n",
               names[method], fs, fr, k, it, worst, table ? "LSB" : "   ", worst_below, worst_above, bound);
    if (verbose && nonmono) printf("           %d rises within s <= 3/2, largest %.3f LSB\n", nonmono, rise);
}

/* The whole unit on random unit vectors shortened by interpolation, against the double
 * normalisation, and the zero vector. */
static void vectors(void)
{
    spanfx_design d;
    spanfx_design_set_default(&d);
    d.norm_method = SPANFX_NORM_EXACT;
    spanfx_norm_unit ex, nr;
    spanfx_norm_init(&ex, &d);
    d.norm_method = SPANFX_NORM_LUT_NR;
    d.norm_nr_iterations = 2;
    spanfx_norm_init(&nr, &d);
    enum { N = 4000 };
    static int64_t in[3][N];
    static int32_t oe[3][N], on[3][N];
    const int64_t *const ip[3] = {in[0], in[1], in[2]};
    int32_t *const pe[3] = {oe[0], oe[1], oe[2]}, *const pn[3] = {on[0], on[1], on[2]};
    for (int p = 0; p < N; p++) {
        double v[3], len = 0.0, t = 0.3 + 0.7 * (double)(check_rand() % 1000) / 1000.0;
        for (int i = 0; i < 3; i++) {
            v[i] = (double)(check_rand() % 2001) - 1000.0;
            len += v[i] * v[i];
        }
        len = sqrt(len);
        for (int i = 0; i < 3; i++) in[i][p] = (int64_t)llround(ldexp(t * v[i] / len, d.normal_dda_frac_bits));
    }
    in[0][0] = in[1][0] = in[2][0] = 0;
    spanfx_counters c;
    memset(&c, 0, sizeof c);
    spanfx_norm_run(&ex, ip, N, pe, &c);
    CHECK(c.norm_degenerate == 1 && oe[0][0] == 0 && oe[1][0] == 0 && oe[2][0] == 0, "zero normal -> zero vector, counted");
    double worst_exact = 0.0, worst_nr = 0.0;
    spanfx_norm_run(&nr, ip, N, pn, &c);
    for (int p = 1; p < N; p++) {
        double len = sqrt((double)(in[0][p] * in[0][p] + in[1][p] * in[1][p] + in[2][p] * in[2][p]));
        for (int i = 0; i < 3; i++) {
            double want = ldexp((double)in[i][p] / len, d.unit_frac_bits);
            worst_exact = fmax(worst_exact, fabs((double)oe[i][p] - want));
            worst_nr = fmax(worst_nr, fabs((double)on[i][p] - want));
        }
    }
    CHECK(worst_exact <= 0.5 + 1e-9, "exact method within half an LSB of the unit vector (%.4f)", worst_exact);
    CHECK(worst_nr <= 1.5, "lut_nr (k 6, 2 steps) within 1.5 LSB of the unit vector (%.4f)", worst_nr);
    CHECK(c.norm_degenerate == 2, "both units count the zero normal");
    if (verbose) printf("  vectors: exact %.4f LSB, lut_nr %.4f LSB of sQ1.%d\n", worst_exact, worst_nr, d.unit_frac_bits);
}

int main(int argc, char **argv)
{
    verbose = argc > 1 && strcmp(argv[1], "-v") == 0;
    static const int fss[] = {8, 12, 16}, frs[] = {8, 12, 16, 20};
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 4; b++) {
            int fs = fss[a], fr = frs[b];
            sweep(SPANFX_NORM_NONE, fs, fr, 6, 0);
            sweep(SPANFX_NORM_TAYLOR1, fs, fr, 6, 0);
            sweep(SPANFX_NORM_TAYLOR2, fs, fr, 6, 0);
            for (int k = 4; k <= 8; k += 2) {
                if (k > fs) continue;
                sweep(SPANFX_NORM_LUT, fs, fr, k, 0);
                sweep(SPANFX_NORM_LUT_LERP, fs, fr, k, 0);
                for (int it = 0; it <= 2; it++) sweep(SPANFX_NORM_LUT_NR, fs, fr, k, it);
            }
        }
    vectors();
    return check_report("test_normalise");
}
