/* Perspective divider (persp.h): every method against a rational evaluation of A / Q on random
 * registers at several widths, with 128-bit integers standing in for the divider; the bounds of
 * the header, correct rounding of exact, the subdivided span drawn in pieces as in one, and the
 * saturations. `test_persp -v` prints the measured errors. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "../../rtl_model/persp.h"
#include "../../rtl_model/spandda.h"
#include "check.h"

typedef unsigned __int128 u128;

/* round_half_even(a 2^f / q), the definition, by 128-bit division */
static int64_t ref_exact(int64_t a, int64_t q, int f)
{
    const int neg = a < 0;
    const u128 num = (u128)(neg ? -(u128)a : (u128)a) << f;
    const u128 den = (u128)q;
    u128 quo = (u128)(num / den);
    const u128 rem = (u128)(num % den);
    if (2 * rem > (u128)q || (2 * rem == (u128)q && (quo & 1))) quo++;
    return neg ? -(int64_t)quo : (int64_t)quo;
}

static double recip_rel(int rf, int k, int it)
{
    double e = ldexp(1.0, -(k + 1)) + ldexp(1.0, -rf);
    for (int i = 0; i < it; i++) e = e * e + 3.0 * ldexp(1.0, -rf);
    return 2.0 * (e + ldexp(1.0, -rf));
}

static spanfx_persp_unit unit(int method, int di, int f, int span, int rf, int k, int it)
{
    spanfx_design d;
    spanfx_design_set_default(&d);
    d.persp_method = method;
    d.persp_span = span;
    d.persp_recip_frac_bits = rf;
    d.persp_recip_seed_bits = k;
    d.persp_recip_iterations = it;
    spanfx_persp_unit u;
    spanfx_persp_init(&u, &d, fx_sq(di, f));
    return u;
}

/* a random q in (2^-ratio_bits, 1] of the register, and a = q x an attribute in [-2^(di-1), 2^(di-1)) */
static void random_pair(int di, int f, int ratio_bits, int64_t *a, int64_t *q)
{
    const int64_t one = INT64_C(1) << f;
    const int64_t lo = one >> ratio_bits;
    *q = lo + (int64_t)(check_rand() % (uint64_t)(one - lo + 1));
    const double attr = ldexp((double)(int64_t)(check_rand() % (UINT64_C(1) << 40)) - ldexp(1.0, 39), di - 40);
    *a = (int64_t)llround(attr * (double)*q);
}

static void divide_methods(int verbose)
{
    static const int fs[] = {12, 16, 24, 32};
    for (int w = 0; w < 4; w++) {
        const int f = fs[w], di = f == 32 ? 8 : 4;
        spanfx_persp_unit ue = unit(SPANFX_PERSP_EXACT, di, f, 16, 20, 6, 1);
        int bad = 0;
        for (int s = 0; s < 100000; s++) {
            int64_t a, q;
            random_pair(di, f, 1 + (int)(check_rand() % 10), &a, &q);
            uint64_t sat = 0;
            const int64_t got = spanfx_persp_exact(&ue, a, q, &sat);
            const int64_t want = ref_exact(a, q, f);
            if (want > fx_max(ue.reg) || want < fx_min(ue.reg)) continue;
            bad += got != want || sat != 0;
        }
        CHECK(bad == 0, "exact f %d: %d quotients not correctly rounded", f, bad);
        /* ties: a 2^f / 2^(f+1) = a / 2 for odd a goes to the even neighbour */
        int ties = 0;
        for (int64_t a = -41; a <= 41; a += 2) {
            uint64_t sat = 0;
            ties += spanfx_persp_exact(&ue, a, INT64_C(2) << f, &sat) != ref_exact(a, INT64_C(2) << f, f);
        }
        CHECK(ties == 0 && spanfx_persp_exact(&ue, 3, INT64_C(2) << f, &(uint64_t){0}) == 2 &&
                  spanfx_persp_exact(&ue, 5, INT64_C(2) << f, &(uint64_t){0}) == 2,
              "exact f %d: %d ties not to even", f, ties);
        static const int rks[][3] = {{12, 4, 0}, {16, 6, 1}, {20, 6, 1}, {24, 8, 2}, {28, 8, 2}};
        for (int r = 0; r < 5; r++) {
            const int rf = rks[r][0], k = rks[r][1], it = rks[r][2];
            spanfx_persp_unit ur = unit(SPANFX_PERSP_RECIP, di, f, 16, rf, k, it);
            const double rel = recip_rel(rf, k, it);
            double worst = 0.0;
            int over = 0;
            for (int s = 0; s < 50000; s++) {
                int64_t a, q;
                random_pair(di, f, 1 + (int)(check_rand() % 10), &a, &q);
                const double exact = ldexp((double)a, f) / (double)q;
                if (fabs(exact) > (double)fx_max(ur.reg)) continue;
                uint64_t sat = 0;
                const int64_t got = spanfx_persp_divide(&ur, a, q, &sat);
                const double e = fabs((double)got - exact), bound = fabs(exact) * rel + 0.5 + 1e-9 * fabs(exact);
                if (e / (fabs(exact) * rel + 0.5) > worst) worst = e / (fabs(exact) * rel + 0.5);
                over += e > bound;
            }
            CHECK(over == 0, "recip f %d rf %d k %d it %d: %d quotients beyond |a| rel + 1/2", f, rf, k, it, over);
            if (verbose)
                printf("  recip f=%2d rf=%2d k=%d it=%d: worst error %.3f of its bound (rel %.2e)\n", f, rf, k, it,
                       worst, rel);
        }
    }
}

/* Saturation: Q <= 0 gives 0, a quotient beyond the register its limit; both counted. */
static void saturations(void)
{
    for (int method = 0; method < 2; method++) {
        spanfx_persp_unit u = unit(method, 2, 16, 16, 20, 6, 2);
        uint64_t sat = 0;
        CHECK(spanfx_persp_divide(&u, 12345, 0, &sat) == 0 && sat == 1, "q = 0 (method %d)", method);
        CHECK(spanfx_persp_divide(&u, -12345, -7, &sat) == 0 && sat == 2, "q < 0 (method %d)", method);
        CHECK(spanfx_persp_divide(&u, fx_max(u.reg), 3, &sat) == fx_max(u.reg) && sat == 3, "large (method %d)",
              method);
        CHECK(spanfx_persp_divide(&u, fx_min(u.reg), 3, &sat) == fx_min(u.reg) && sat == 4, "negative (method %d)",
              method);
        CHECK(spanfx_persp_divide(&u, 1 << 15, 1 << 16, &sat) == 1 << 15 && sat == 4, "a half (method %d)", method);
    }
}

/* The subdivided span: exact at 0, N, 2N, ... and the last pixel, the chord between within
 * 1 LSB + m^2/8 max|a''|, and any split into pieces the same values and counts. */
static void subdivide(int verbose)
{
    static const int Ns[] = {2, 4, 16, 64};
    double worst = 0.0;
    for (int t = 0; t < 4; t++) {
        const int N = Ns[t], f = 20, di = 4;
        spanfx_persp_unit u = unit(SPANFX_PERSP_SUBDIVIDE, di, f, N, 20, 6, 1);
        for (int s = 0; s < 2000; s++) {
            const int64_t n = 1 + (int64_t)(check_rand() % 300);
            /* q from q0 to q1 over the span, both in (2^-6, 1], and a = q attr, attr linear */
            const double q0 = 1.0 / (1.0 + (double)(check_rand() % 6300) / 100.0);
            const double q1 = 1.0 / (1.0 + (double)(check_rand() % 6300) / 100.0);
            const double t0 = ((double)(check_rand() % 2001) - 1000.0) / 500.0, t1 = ((double)(check_rand() % 2001) - 1000.0) / 500.0;
            const double one = ldexp(1.0, f);
            int64_t start[2], g[2];
            start[1] = (int64_t)llround(q0 * one);
            g[1] = n > 1 ? (int64_t)llround((q1 - q0) * one / (double)(n - 1)) : 0;
            start[0] = (int64_t)llround(q0 * t0 * one);
            g[0] = n > 1 ? (int64_t)llround((q1 * t1 - q0 * t0) * one / (double)(n - 1)) : 0;
            /* the span DDA's values in, a out (subdivide reads only its exact points' closed form) */
            int64_t whole[300], piece[300], qv[300];
            spanfx_span_run(start[0], g[0], n, u.reg, whole);
            spanfx_span_run(start[0], g[0], n, u.reg, piece);
            spanfx_span_run(start[1], g[1], n, u.reg, qv);
            int64_t *ow[2] = {whole, qv};
            uint64_t sat_w = 0, sat_p = 0;
            spanfx_persp_span(&u, start, g, 1, n, 0, n, ow, &sat_w);
            for (int64_t k0 = 0; k0 < n;) {
                const int64_t m = 1 + (int64_t)(check_rand() % (uint64_t)(n - k0));
                int64_t *op[2] = {piece + k0, qv + k0};
                spanfx_persp_span(&u, start, g, 1, n, k0, m, op, &sat_p);
                k0 += m;
            }
            int same = sat_w == sat_p;
            for (int64_t k = 0; k < n; k++) same &= whole[k] == piece[k];
            CHECK(same, "N %d n %lld: pieces differ from the whole span", N, (long long)n);
            for (int64_t k = 0; k < n; k++) {
                const int64_t A = start[0] + k * g[0], Q = start[1] + k * g[1];
                const double exact = ldexp((double)A, f) / (double)Q;
                if (k % N == 0 || k == n - 1) {
                    CHECK(whole[k] == ref_exact(A, Q, f), "N %d: exact point %lld", N, (long long)k);
                    continue;
                }
                /* the segment's chord bound from the header: m^2/8 max|a''|, a'' = -2 (gQ/Q) a' */
                const int64_t s0 = k / N * N, e0 = s0 + N < n - 1 ? s0 + N : n - 1;
                const double m = (double)(e0 - s0);
                double d2 = 0.0;
                for (int64_t j = s0; j <= e0; j++) {
                    const double Qj = (double)(start[1] + j * g[1]), Aj = (double)(start[0] + j * g[0]);
                    const double a1 = ((double)g[0] * Qj - Aj * (double)g[1]) / (Qj * Qj);
                    const double dd = fabs(2.0 * (double)g[1] / Qj * a1) * one;
                    if (dd > d2) d2 = dd;
                }
                const double bound = 1.0 + m * m / 8.0 * d2 * 1.0001 + 1e-6;
                const double e = fabs((double)whole[k] - exact);
                CHECK(e <= bound, "N %d n %lld k %lld: error %.3f > bound %.3f", N, (long long)n, (long long)k, e,
                      bound);
                if (e > worst) worst = e;
            }
        }
    }
    if (verbose) printf("  subdivide: worst error %.3f LSB\n", worst);
}

static void cycles(void)
{
    spanfx_persp_unit u = unit(SPANFX_PERSP_SUBDIVIDE, 6, 24, 16, 20, 6, 1);
    /* a divider's di + f + 2 = 32 cycles: points {0, 12}, two divisions, and the last segment's
     * chord step */
    CHECK(spanfx_persp_span_cycles(&u, 13, 1) == 3 * 32, "13 pixels");
    /* points {0, 16}: a full segment needs no chord divider */
    CHECK(spanfx_persp_span_cycles(&u, 17, 1) == 2 * 32, "17 pixels");
    /* long spans between rare divisions run at the lanes' rate: 26 points of 32 cycles */
    spanfx_persp_unit u64 = unit(SPANFX_PERSP_SUBDIVIDE, 6, 24, 64, 20, 6, 1);
    CHECK(spanfx_persp_span_cycles(&u64, 1601, 1) == 1601, "1601 pixels");
    CHECK(spanfx_persp_span_cycles(&u, 1601, 1) == 101 * 32, "1601 pixels, a division every 16");
    CHECK(spanfx_persp_span_cycles(&u, 1, 1) == 32, "1 pixel");
    spanfx_persp_unit e = unit(SPANFX_PERSP_EXACT, 6, 24, 16, 20, 6, 1);
    CHECK(spanfx_persp_span_cycles(&e, 13, 4) == 4 && spanfx_persp_latency(&e) == 32, "exact");
    spanfx_persp_unit r = unit(SPANFX_PERSP_RECIP, 6, 24, 16, 20, 6, 2);
    CHECK(spanfx_persp_span_cycles(&r, 13, 1) == 13 && spanfx_persp_latency(&r) == 6, "recip");
}

int main(int argc, char **argv)
{
    const int verbose = argc > 1 && strcmp(argv[1], "-v") == 0;
    divide_methods(verbose);
    saturations();
    subdivide(verbose);
    cycles();
    return check_report("test_persp");
}
