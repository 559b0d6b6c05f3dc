/* setup.c: triangle setup (contract, formats and bounds in setup.h). */
#include "setup.h"

void spanfx_setup_init(spanfx_setup_unit *u, const spanfx_design *d, fx_fmt reg, int in_frac)
{
    u->reg = reg;
    u->sp = d->subpixel_bits;
    u->cf = in_frac;
    u->zf = spanfx_depth_bits(d);
    u->prestep = d->prestep;
    u->grad_round = (fx_round)d->grad_round;
    spanfx_recip_init(&u->recip, d);
}

void spanfx_edge_make(spanfx_edge *e, int64_t xa, int64_t ya, int64_t xb, int64_t yb, int64_t U)
{
    e->xa = xa;
    e->ya = ya;
    e->yb = yb;
    e->dx = xb - xa;
    e->dy = yb - ya;
    e->den = U * e->dy;
    if (e->den > 0) {
        e->qs = fx_div_floor(U * e->dx, e->den);
        e->rs = U * e->dx - e->qs * e->den;
    } else {
        e->qs = e->rs = 0;
    }
}

int64_t spanfx_row_at_or_below(int64_t y, int64_t h, int64_t U)
{
    return fx_div_ceil(y - h, U);
}

/* spanfx_setup_quotient, inlined into triangle setup (8 a triangle with depth). */
static inline int64_t setup_quotient(const spanfx_setup_unit *u, int64_t num, int k, spanfx_recip r, int a_neg,
                                     spanfx_counters *c)
{
    if (num == 0) return 0;
    int neg = (num < 0) != a_neg;
    uint64_t mag = num < 0 ? (uint64_t)0 - (uint64_t)num : (uint64_t)num;
    int big = 0;
    const uint64_t g = spanfx_recip_apply(r, mag, k, u->grad_round, (uint64_t)fx_max(u->reg) + (neg ? 1u : 0u), &big);
    if (big) SPANFX_COUNT(c->sat[SPANFX_UNIT_SETUP], 1);
    return neg ? -(int64_t)(g - 1u) - 1 : (int64_t)g;
}

int64_t spanfx_setup_quotient(const spanfx_setup_unit *u, int64_t num, int k, spanfx_recip r, int a_neg,
                              spanfx_counters *c)
{
    return setup_quotient(u, num, k, r, a_neg, c);
}

int spanfx_setup_triangle(const spanfx_setup_unit *u, const int64_t x[3], const int64_t y[3],
                          const int64_t *attr, int nch, int zch, const int64_t *flat, spanfx_setup_out *o,
                          spanfx_counters *c)
{
    const int64_t h = INT64_C(1) << u->sp, U = 2 * h;
    int64_t dx1 = x[1] - x[0], dy1 = y[1] - y[0], dx2 = x[2] - x[0], dy2 = y[2] - y[0];
    int64_t area = dx1 * dy2 - dx2 * dy1;
    if (area == 0) return 0;

    /* Sort vertices by y (stable, so equal-y vertices keep stream order). */
    int t = 0, m = 1, b = 2, s;
    if (y[m] < y[t]) { s = t; t = m; m = s; }
    if (y[b] < y[m]) { s = m; m = b; b = s; }
    if (y[m] < y[t]) { s = t; t = m; m = s; }
    int64_t xt = 2 * x[t], yt = 2 * y[t], xm = 2 * x[m], ym = 2 * y[m], xb = 2 * x[b], yb = 2 * y[b];
    spanfx_edge_make(&o->edge[0], xt, yt, xb, yb, U);
    spanfx_edge_make(&o->edge[1], xt, yt, xm, ym, U);
    spanfx_edge_make(&o->edge[2], xm, ym, xb, yb, U);
    /* The middle vertex lies left of the long edge iff this cross product is positive. */
    int64_t cross = (xb - xt) * (ym - yt) - (xm - xt) * (yb - yt);
    o->long_is_left = cross < 0;
    o->row_top = spanfx_row_at_or_below(yt, h, U);
    o->row_mid = spanfx_row_at_or_below(ym, h, U);
    o->row_end = spanfx_row_at_or_below(yb, h, U);
    o->x0 = 2 * x[0];
    o->y0 = 2 * y[0];

    int shift_in = u->reg.frac_bits - u->cf;
    if (!attr) {
        o->nch = 0;
        for (int k = 0; k < 3; k++) {
            o->c0[k] = fx_narrow(flat[k], -shift_in, u->reg, FX_TRUNC, FX_SAT, &c->sat[SPANFX_UNIT_SETUP]);
            o->gx[k] = o->gy[k] = 0;
        }
        return 1;
    }
    o->nch = nch;
    uint64_t amag = area < 0 ? (uint64_t)0 - (uint64_t)area : (uint64_t)area;
    spanfx_recip r = spanfx_recip_eval(&u->recip, amag, c);
    for (int k = 0; k < nch; k++) {
        int64_t c0 = attr[0 * nch + k], dc1 = attr[1 * nch + k] - c0, dc2 = attr[2 * nch + k] - c0;
        const int in = k == zch ? u->zf : u->cf, sh = u->reg.frac_bits - in;
        o->c0[k] = fx_narrow(c0, -sh, u->reg, FX_TRUNC, FX_SAT, &c->sat[SPANFX_UNIT_SETUP]);
        o->gx[k] = setup_quotient(u, dc1 * dy2 - dc2 * dy1, u->sp + sh, r, area < 0, c);
        o->gy[k] = setup_quotient(u, dc2 * dx1 - dc1 * dx2, u->sp + sh, r, area < 0, c);
    }
    return 1;
}

void spanfx_setup_start(const spanfx_setup_unit *u, const spanfx_setup_out *o, int64_t i, int64_t j,
                        int64_t out[SPANFX_MAX_CHANNELS], spanfx_counters *c)
{
    const int64_t h = INT64_C(1) << u->sp;
    if (o->nch == 0) {
        for (int k = 0; k < 3; k++) out[k] = o->c0[k];
        return;
    }
    if (u->prestep) {
        int64_t ox = (2 * i + 1) * h - o->x0, oy = (2 * j + 1) * h - o->y0;
        for (int k = 0; k < o->nch; k++) {
            int64_t d = o->gx[k] * ox + o->gy[k] * oy;
            int64_t v = fx_shr(d, u->sp + 1, u->grad_round) + o->c0[k];
            out[k] = fx_narrow(v, 0, u->reg, FX_TRUNC, FX_SAT, &c->sat[SPANFX_UNIT_SETUP]);
        }
    } else {
        int64_t ox = i - fx_floor_shr(o->x0, u->sp + 1), oy = j - fx_floor_shr(o->y0, u->sp + 1);
        for (int k = 0; k < o->nch; k++) {
            int64_t v = o->c0[k] + o->gx[k] * ox + o->gy[k] * oy;
            out[k] = fx_narrow(v, 0, u->reg, FX_TRUNC, FX_SAT, &c->sat[SPANFX_UNIT_SETUP]);
        }
    }
}
