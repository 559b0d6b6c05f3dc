/* polygon.c: convex polygons by the scanline (bilinear) method (contract in polygon.h). */
#include "polygon.h"

static void chain(const spanfx_setup_unit *u, int n, const int64_t *X, const int64_t *Y, const int64_t *attr, int nch,
                  int zch, int top, int bottom, int dir, spanfx_poly_chain *ch, spanfx_counters *c)
{
    const int64_t h = INT64_C(1) << u->sp, U = 2 * h;
    ch->n = 0;
    for (int a = top; a != bottom;) {
        int b = (a + dir + n) % n;
        if (Y[b] > Y[a]) {
            spanfx_poly_edge *pe = &ch->edge[ch->n++];
            spanfx_edge_make(&pe->e, X[a], Y[a], X[b], Y[b], U);
            pe->row_top = spanfx_row_at_or_below(Y[a], h, U);
            pe->row_end = spanfx_row_at_or_below(Y[b], h, U);
            pe->rdy = spanfx_recip_eval(&u->recip, (uint64_t)pe->e.dy, c);
            for (int k = 0; k < nch; k++) {
                int64_t fa = attr[a * nch + k], fb = attr[b * nch + k];
                const int shift_in = u->reg.frac_bits - (k == zch ? u->zf : u->cf);
                pe->fa[k] = fx_narrow(fa, -shift_in, u->reg, FX_TRUNC, FX_SAT, &c->sat[SPANFX_UNIT_SETUP]);
                /* step per scanline (U doubled units): (fb - fa) U 2^(df-cf) / dy */
                pe->gy[k] = spanfx_setup_quotient(u, fb - fa, shift_in + u->sp + 1, pe->rdy, 0, c);
            }
        }
        a = b;
    }
}

int spanfx_poly_setup(const spanfx_setup_unit *u, int n, const int64_t *x, const int64_t *y, const int64_t *attr,
                      int nch, int zch, const int64_t *flat, spanfx_poly_out *o, spanfx_counters *c)
{
    int64_t X[SPANFX_POLY_MAX_VERTS], Y[SPANFX_POLY_MAX_VERTS], area = 0;
    int top = 0, bottom = 0;
    for (int k = 0; k < n; k++) {
        X[k] = 2 * x[k];
        Y[k] = 2 * y[k];
        if (Y[k] < Y[top]) top = k;
        if (Y[k] > Y[bottom]) bottom = k;
    }
    for (int k = 0; k < n; k++) area += X[k] * Y[(k + 1) % n] - X[(k + 1) % n] * Y[k];
    if (area == 0) return 0;
    const int shift_in = u->reg.frac_bits - u->cf;
    o->nch = attr ? nch : 0;
    for (int k = 0; k < 3; k++)
        o->c0[k] = attr ? 0 : fx_narrow(flat[k], -shift_in, u->reg, FX_TRUNC, FX_SAT, &c->sat[SPANFX_UNIT_SETUP]);
    /* y down: a positive shoelace area runs clockwise on screen, so the chain in index order
     * from the top vertex is the right one */
    const int fwd = area > 0 ? 1 : -1;
    chain(u, n, X, Y, attr, o->nch, zch, top, bottom, -fwd, &o->left, c);
    chain(u, n, X, Y, attr, o->nch, zch, top, bottom, fwd, &o->right, c);
    const int64_t h = INT64_C(1) << u->sp, U = 2 * h;
    o->row_top = spanfx_row_at_or_below(Y[top], h, U);
    o->row_end = spanfx_row_at_or_below(Y[bottom], h, U);
    return 1;
}

void spanfx_poly_edge_values(const spanfx_setup_unit *u, const spanfx_poly_edge *pe, int nch, int64_t row,
                             int64_t out[SPANFX_MAX_CHANNELS], spanfx_counters *c)
{
    const int64_t h = INT64_C(1) << u->sp;
    for (int k = 0; k < nch; k++) {
        int64_t v;
        if (u->prestep) {
            int64_t oy = (2 * row + 1) * h - pe->e.ya;  /* doubled units below the top vertex */
            v = pe->fa[k] + fx_shr(pe->gy[k] * oy, u->sp + 1, u->grad_round);
        } else {
            v = pe->fa[k] + pe->gy[k] * (row - fx_floor_shr(pe->e.ya, u->sp + 1));
        }
        out[k] = fx_narrow(v, 0, u->reg, FX_TRUNC, FX_SAT, &c->sat[SPANFX_UNIT_SETUP]);
    }
}

int64_t spanfx_poly_offset(const spanfx_setup_unit *u, const spanfx_poly_edge *pe, int64_t r)
{
    (void)u;
    int big;
    if (r <= 0) return 0;
    /* r / dy at XF bits is r Y 2^(XF - shift); a narrow reciprocal of a short edge has
     * shift < XF, and the product is then scaled up, exactly (it stays below U 2^XF) */
    const int sh = pe->rdy.shift - SPANFX_POLY_XF;
    if (sh < 0) return (int64_t)(((uint64_t)r * pe->rdy.mant) << -sh);
    return (int64_t)fx_shr_mag(fx_mul_u64((uint64_t)r, pe->rdy.mant), sh, FX_HALF_EVEN, &big);
}

int spanfx_poly_span(const spanfx_setup_unit *u, int nch, const spanfx_poly_edge *le, const spanfx_walk_edge *lw,
                     const int64_t fl[SPANFX_MAX_CHANNELS], const spanfx_poly_edge *re, const spanfx_walk_edge *rw,
                     const int64_t fr[SPANFX_MAX_CHANNELS], int64_t g[SPANFX_MAX_CHANNELS],
                     int64_t start[SPANFX_MAX_CHANNELS], spanfx_counters *c)
{
    const int64_t U = INT64_C(2) << u->sp;
    const int64_t ol = spanfx_poly_offset(u, le, lw->r), orr = spanfx_poly_offset(u, re, rw->r);
    const int64_t width = (rw->i - lw->i) * (U << SPANFX_POLY_XF) + ol - orr;
    if (width <= 0) return 0;
    spanfx_recip rw_recip = spanfx_recip_eval(&u->recip, (uint64_t)width, c);
    for (int k = 0; k < nch; k++) {
        /* per pixel: (f_R - f_L) U 2^XF / width; start: f_L + g o_L / (U 2^XF) */
        g[k] = spanfx_setup_quotient(u, fr[k] - fl[k], u->sp + 1 + SPANFX_POLY_XF, rw_recip, 0, c);
        int64_t v = fl[k] + fx_shr(g[k] * ol, u->sp + 1 + SPANFX_POLY_XF, u->grad_round);
        start[k] = fx_narrow(v, 0, u->reg, FX_TRUNC, FX_SAT, &c->sat[SPANFX_UNIT_SETUP]);
    }
    return 1;
}
