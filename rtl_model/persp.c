/* persp.c: the perspective divider (contract, methods and error bounds in persp.h). */
#include "persp.h"

void spanfx_persp_init(spanfx_persp_unit *u, const spanfx_design *d, fx_fmt reg)
{
    u->method = d->persp_method;
    u->span = d->persp_span;
    u->reg = reg;
    spanfx_recip_init_with(&u->recip, SPANFX_RECIP_NR, d->persp_recip_frac_bits, d->persp_recip_seed_bits,
                           d->persp_recip_iterations);
}

/* round_half_even(a 2^f / q) for a >= 0, q > 0, or *big when it exceeds lim. Long division in
 * steps of 16 quotient bits: the remainder stays below q < 2^41 (reg at most 41 bits), so its
 * shifted value fits 64 bits. */
static uint64_t div_mag(uint64_t a, uint64_t q, int f, uint64_t lim, int *big)
{
    uint64_t quo = a / q, rem = a % q;
    if (quo > (lim >> f)) {
        *big = 1;
        return lim;
    }
    for (int left = f + 1; left > 0;) { /* f fraction bits and a guard bit */
        const int s = left < 16 ? left : 16;
        rem <<= s;
        quo = (quo << s) | (rem / q);
        rem %= q;
        left -= s;
    }
    const uint64_t guard = quo & 1u;
    quo >>= 1;
    if (guard && (rem != 0 || (quo & 1u))) quo += 1u;
    if (quo > lim) {
        *big = 1;
        return lim;
    }
    return quo;
}

static uint64_t magnitude(int64_t v)
{
    return v < 0 ? (uint64_t)0 - (uint64_t)v : (uint64_t)v;
}

static int64_t signed_of(uint64_t mag, int neg)
{
    return neg ? -(int64_t)(mag - 1u) - 1 : (int64_t)mag;
}

/* a / q by `method` (the exact divider, or recip's reciprocal and product), the cases with no
 * quotient to form and the clamp common to both */
static int64_t divide(const spanfx_persp_unit *u, int method, int64_t a, int64_t q, uint64_t *sat)
{
    if (q <= 0) {
        SPANFX_COUNT(*sat, 1);
        return 0;
    }
    if (a == 0) return 0;
    const int neg = a < 0, f = u->reg.frac_bits;
    const uint64_t lim = (uint64_t)fx_max(u->reg) + (neg ? 1u : 0u);
    int big = 0;
    const uint64_t m = method == SPANFX_PERSP_RECIP
                           ? spanfx_recip_apply(spanfx_recip_eval(&u->recip, (uint64_t)q, NULL), magnitude(a), f,
                                                FX_HALF_EVEN, lim, &big)
                           : div_mag(magnitude(a), (uint64_t)q, f, lim, &big);
    if (big) SPANFX_COUNT(*sat, 1);
    return signed_of(m, neg);
}

int64_t spanfx_persp_exact(const spanfx_persp_unit *u, int64_t a, int64_t q, uint64_t *sat)
{
    return divide(u, SPANFX_PERSP_EXACT, a, q, sat);
}

int64_t spanfx_persp_divide(const spanfx_persp_unit *u, int64_t a, int64_t q, uint64_t *sat)
{
    return divide(u, u->method == SPANFX_PERSP_RECIP ? SPANFX_PERSP_RECIP : SPANFX_PERSP_EXACT, a, q, sat);
}

static int64_t dda_at(const spanfx_persp_unit *u, int64_t start, int64_t g, int64_t k)
{
    return fx_add_wrap(start, fx_mul_wrap(g, k, u->reg), u->reg);
}

void spanfx_persp_span(const spanfx_persp_unit *u, const int64_t *start, const int64_t *g, int na,
                       int64_t n, int64_t k0, int64_t m, int64_t *const *vals, uint64_t *sat)
{
    if (u->method != SPANFX_PERSP_SUBDIVIDE) {
        for (int64_t k = 0; k < m; k++)
            for (int ch = 0; ch < na; ch++) vals[ch][k] = spanfx_persp_divide(u, vals[ch][k], vals[na][k], sat);
        return;
    }
    /* The segments [s, e] meeting [k0, k0 + m): s a multiple of N, e = min(s + N, n - 1); a
     * segment writes [s, e), the last one [s, e]. Each exact point of the span counts its
     * saturation once: a multiple of N where it starts a segment, the last pixel where it is not
     * one. */
    const int64_t N = u->span, end = k0 + m;
    for (int64_t s = k0 / N * N; s < end; s += N) {
        const int64_t e = s + N < n - 1 ? s + N : n - 1;
        const int last = e == n - 1;
        const int64_t k_lo = s > k0 ? s : k0, k_top = last ? e + 1 : e, k_hi = k_top < end ? k_top : end;
        const int own_s = s >= k0, own_e = last && e % N != 0 && e >= k0 && e < end;
        const int64_t qs = dda_at(u, start[na], g[na], s), qe = dda_at(u, start[na], g[na], e);
        for (int ch = 0; ch < na; ch++) {
            uint64_t other = 0; /* a point another piece of the span counts */
            const int64_t as = spanfx_persp_exact(u, dda_at(u, start[ch], g[ch], s), qs, own_s ? sat : &other);
            const int64_t ae = e > s ? spanfx_persp_exact(u, dda_at(u, start[ch], g[ch], e), qe, own_e ? sat : &other)
                                     : as;
            const int64_t len = e - s, d = ae - as;
            for (int64_t k = k_lo; k < k_hi; k++)
                vals[ch][k - k0] = len == 0 ? as : as + fx_div_floor(2 * d * (k - s) + len, 2 * len);
        }
    }
}

static int64_t exact_points(int64_t n, int64_t N)
{
    if (n <= 0) return 0;
    return (n + N - 1) / N + ((n - 1) % N != 0);
}

uint64_t spanfx_persp_span_cycles(const spanfx_persp_unit *u, int64_t n, int lanes)
{
    const uint64_t beat = (uint64_t)((n + lanes - 1) / lanes);
    if (u->method != SPANFX_PERSP_SUBDIVIDE || n <= 0) return beat;
    const int f = u->reg.frac_bits, di = u->reg.int_bits;
    /* every exact point, and the short last segment's chord step: a divider's di + f + 2 each */
    const uint64_t div = ((uint64_t)exact_points(n, u->span) + ((n - 1) % u->span != 0 ? 1u : 0u)) *
                         (uint64_t)(di + f + 2);
    return div > beat ? div : beat;
}

int spanfx_persp_latency(const spanfx_persp_unit *u)
{
    if (u->method == SPANFX_PERSP_RECIP) return 2 + 2 * u->recip.iterations;
    return u->reg.int_bits + u->reg.frac_bits + 2;
}
