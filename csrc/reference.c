/* reference.c: the double-precision reference renderer (contract in spanfx.h).
 *
 * A separate code path from the model, written from the mathematical definition: for every
 * pixel centre of a triangle's bounding box, the three edge functions are evaluated exactly in
 * integers on the quantised positions (doubled units, see rtl_model/setup.h), a centre on an
 * edge is inside only for left edges and top edges, and the colour is the barycentric
 * combination of the float vertex colours. Later primitives overwrite earlier ones.
 */
#include "spanfx.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../rtl_model/presence.h"
#include "../rtl_model/shader.h"

/* v scaled to unit length, or the zero vector for a zero v. */
static void unit3(const double v[3], double out[3])
{
    double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int i = 0; i < 3; i++) out[i] = len > 0.0 ? v[i] / len : 0.0;
}

/* x^n for the integer shininess n (1..2048) by binary powering, low bit first: within
 * 2 log2(n) ulp of x^n, far below any output LSB, and a sequence of multiplies that a block of
 * pixels repeats in vector code (phong_row) exactly. */
static double ipow(double x, int n)
{
    double acc = 1.0, b = x;
    for (int e = n; e > 0; e >>= 1) {
        if (e & 1) acc *= b;
        b *= b;
    }
    return acc;
}

/* Phong shading of a unit normal n (shader.h, in double, exact power); pl, ph: per-pixel unit
 * L and H of each light (n_lights x 3). */
static void phong_shade(const spanfx_design *d, const spanfx_stream *s, const spanfx_stream_float *f, int64_t m,
                        const double n[3], const double *pl, const double *ph, double out[3])
{
    const int64_t nl = s->n_lights;
    const int shin = s->mat_shininess[m];
    for (int ch = 0; ch < 3; ch++) out[ch] = f->mat_ambient[m * 3 + ch];
    for (int64_t k = 0; k < nl; k++) {
        const double *L = pl + k * 3, *H = ph + k * 3;
        double ndl = n[0] * L[0] + n[1] * L[1] + n[2] * L[2];
        if (ndl <= 0.0) continue;
        double x = d->shade_model == 1 ? 2.0 * ndl * n[2] - L[2] : n[0] * H[0] + n[1] * H[1] + n[2] * H[2];
        double spec = x > 0.0 ? ipow(x, shin) : 0.0;
        for (int ch = 0; ch < 3; ch++)
            out[ch] += f->mat_diffuse[(m * nl + k) * 3 + ch] * ndl + f->mat_specular[(m * nl + k) * 3 + ch] * spec;
    }
}

/* E_ab(p) = (b.x - a.x)(p.y - a.y) - (b.y - a.y)(p.x - a.x); positive inside a triangle
 * whose doubled area is positive. A centre on the edge counts iff the interior lies toward +x
 * (dy < 0) or, for a horizontal edge, toward +y (dx > 0): the top-left rule. */
typedef struct ref_edge {
    int64_t ax, ay, dx, dy;
    int tie_in;
} ref_edge;

static ref_edge make_edge(int64_t ax, int64_t ay, int64_t bx, int64_t by)
{
    ref_edge e = {ax, ay, bx - ax, by - ay, 0};
    e.tie_in = e.dy < 0 || (e.dy == 0 && e.dx > 0);
    return e;
}

static int64_t edge_eval(const ref_edge *e, int64_t px, int64_t py)
{
    return e->dx * (py - e->ay) - e->dy * (px - e->ax);
}

/* Pixel columns [*i0, *i1] and rows [*j0, *j1] on screen whose centres (2i+1)h can fall inside
 * the bounding box of doubled coordinates [xmin, xmax] x [ymin, ymax]. */
static void box_pixels(int64_t xmin, int64_t xmax, int64_t ymin, int64_t ymax, int64_t h, int64_t W, int64_t H,
                       int64_t *i0, int64_t *i1, int64_t *j0, int64_t *j1)
{
    *i0 = fx_div_floor(xmin - h, 2 * h);
    *i1 = fx_div_ceil(xmax - h, 2 * h);
    *j0 = fx_div_floor(ymin - h, 2 * h);
    *j1 = fx_div_ceil(ymax - h, 2 * h);
    if (*i0 < 0) *i0 = 0;
    if (*j0 < 0) *j0 = 0;
    if (*i1 > W - 1) *i1 = W - 1;
    if (*j1 > H - 1) *j1 = H - 1;
}

/* The columns [*lo, *hi] of row centre py inside edge e, among [*lo, *hi]: E(i) at the centre
 * (2i+1)h is linear in i, so the inside test (E >= 0, or > 0 without the tie) bounds i on one
 * side, found by exact division; the same pixels as testing each centre. */
static void edge_columns(const ref_edge *e, int64_t py, int64_t h, int64_t *lo, int64_t *hi)
{
    const int64_t t = e->tie_in ? 0 : 1;
    const int64_t B = e->dx * (py - e->ay) - e->dy * (h - e->ax); /* E(i) = B - dy 2h i */
    const int64_t s = 2 * h * e->dy;
    if (s == 0) {
        if (B < t) *hi = *lo - 1;
        return;
    }
    if (s < 0) {
        const int64_t m = fx_div_ceil(t - B, -s);
        if (m > *lo) *lo = m;
    } else {
        const int64_t m = fx_div_floor(B - t, s);
        if (m < *hi) *hi = m;
    }
}

static int64_t min3(int64_t a, int64_t b, int64_t c) { return a < b ? (a < c ? a : c) : (b < c ? b : c); }
static int64_t max3(int64_t a, int64_t b, int64_t c) { return a > b ? (a > c ? a : c) : (b > c ? b : c); }

/* Gouraud pixels of a row without a depth test, columns lo .. lo + n - 1 (row_value: the
 * attribute at column lo + t): each value depends on its column alone, so the row is a loop
 * without branches that vectorises. Edge values are
 * integers below 2^53 (doubled subpixel coordinates squared), exact in double, so ev0 - t step
 * is the integer a pixel-at-a-time walk reaches and the weights and sums are the same doubles;
 * without contraction (ISO C mode), a vector multiply and add round as the scalar ones. */
FX_ALWAYS_INLINE void row_value(const double ev0[3], const double step[3], const double av[3][3], double inv_area,
                                double t, double v[3])
{
    const double w0 = (ev0[0] - t * step[0]) * inv_area, w1 = (ev0[1] - t * step[1]) * inv_area,
                 w2 = (ev0[2] - t * step[2]) * inv_area;
    for (int i = 0; i < 3; i++) v[i] = 0.0 + w0 * av[0][i] + w1 * av[1][i] + w2 * av[2][i];
}

SPANFX_VECTORISED static void gouraud_row(const double ev0[3], const double step[3], const double av[3][3],
                                          double inv_area, int64_t n, double *out, int32_t *ids, int32_t p)
{
    for (int64_t t = 0; t < n; t++) {
        row_value(ev0, step, av, inv_area, (double)t, out + t * 3);
        ids[t] = p;
    }
}

/* Phong pixels of a row without a depth test, every light a frame constant: the pixel walk's
 * interpolation, unit3 and phong_shade, a block of columns at a time, stage by stage, with
 * selects for its branches (a skipped light adds +0.0 to a non-negative sum, which leaves it
 * unchanged): the same doubles, in vector code. */
typedef struct ref_material {
    double ambient[3], diffuse[SPANFX_MAX_LIGHTS][3], specular[SPANFX_MAX_LIGHTS][3];
    double L[SPANFX_MAX_LIGHTS][3], H[SPANFX_MAX_LIGHTS][3];
    int n_lights, shininess, phong;
} ref_material;

SPANFX_VECTORISED static void phong_row(const double ev0[3], const double step[3], const double av[3][3],
                                        double inv_area, int64_t n, const ref_material *rm, double *out,
                                        int32_t *ids, int32_t p)
{
    enum { B = 256 };
    double un[3][B], acc[3][B], ndl[B], pw[B], b[B];
    for (int64_t t0 = 0; t0 < n; t0 += B) {
        const int m = (int)(n - t0 < B ? n - t0 : B);
        for (int t = 0; t < m; t++) {
            double v[3];
            row_value(ev0, step, av, inv_area, (double)(t0 + t), v);
            const double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            for (int i = 0; i < 3; i++) un[i][t] = len > 0.0 ? v[i] / len : 0.0;
        }
        for (int ch = 0; ch < 3; ch++)
            for (int t = 0; t < m; t++) acc[ch][t] = rm->ambient[ch];
        for (int k = 0; k < rm->n_lights; k++) {
            const double *L = rm->L[k], *H = rm->H[k];
            for (int t = 0; t < m; t++) {
                ndl[t] = un[0][t] * L[0] + un[1][t] * L[1] + un[2][t] * L[2];
                const double x = rm->phong ? 2.0 * ndl[t] * un[2][t] - L[2]
                                           : un[0][t] * H[0] + un[1][t] * H[1] + un[2][t] * H[2];
                b[t] = x > 0.0 ? x : 0.0; /* 0^n = 0: the power of a pixel facing away */
                pw[t] = 1.0;
            }
            for (int e = rm->shininess; e > 0; e >>= 1) {
                if (e & 1)
                    for (int t = 0; t < m; t++) pw[t] *= b[t];
                for (int t = 0; t < m; t++) b[t] *= b[t];
            }
            for (int ch = 0; ch < 3; ch++) {
                const double dc = rm->diffuse[k][ch], sc = rm->specular[k][ch];
                for (int t = 0; t < m; t++) acc[ch][t] += ndl[t] > 0.0 ? dc * ndl[t] + sc * pw[t] : 0.0;
            }
        }
        for (int t = 0; t < m; t++) {
            for (int ch = 0; ch < 3; ch++) out[(t0 + t) * 3 + ch] = acc[ch][t];
            ids[t0 + t] = p;
        }
    }
}

/* The constants of material m for phong_row; 0 when a light is interpolated per pixel. */
static int ref_material_of(const spanfx_stream *s, const spanfx_stream_float *f, const spanfx_design *d, int64_t m,
                           ref_material *rm)
{
    const int64_t nl = s->n_lights;
    if (nl > SPANFX_MAX_LIGHTS) return 0;
    for (int64_t k = 0; k < nl; k++)
        if (s->light_interp[k]) return 0;
    rm->n_lights = (int)nl;
    rm->shininess = s->mat_shininess[m];
    rm->phong = d->shade_model == 1;
    for (int ch = 0; ch < 3; ch++) rm->ambient[ch] = f->mat_ambient[m * 3 + ch];
    for (int64_t k = 0; k < nl; k++)
        for (int i = 0; i < 3; i++) {
            rm->diffuse[k][i] = f->mat_diffuse[(m * nl + k) * 3 + i];
            rm->specular[k][i] = f->mat_specular[(m * nl + k) * 3 + i];
            rm->L[k][i] = f->light[k * 3 + i];
            rm->H[k][i] = f->half[k * 3 + i];
        }
    return 1;
}

/* The depth test on exact z (design depth_func) against a double z-buffer, which it updates;
 * without a depth unit (zb NULL) every fragment passes. */
static int depth_pass(const spanfx_design *d, double z, double *zb)
{
    if (!zb) return 1;
    const int f = d->depth_func;
    const int pass = f == 0 ? z < *zb : f == 1 ? z <= *zb : f == 2 ? z > *zb : f == 3 ? z >= *zb : 1;
    if (pass) *zb = z;
    return pass;
}

/* The shaded value of a pixel from its interpolated attribute vector val (nch values). */
static void shade_pixel(const spanfx_design *d, const spanfx_stream *s, const spanfx_stream_float *f, int64_t p,
                        int mode, const double *val, const double *lv, const double *hv, double *out)
{
    if (mode != SPANFX_SHADE_PHONG) {
        for (int ch = 0; ch < 3; ch++) out[ch] = mode == SPANFX_SHADE_FLAT ? f->flat[p * 3 + ch] : val[ch];
        return;
    }
    double un[3];
    unit3(val, un);
    phong_shade(d, s, f, s->prim_material[p], un, lv, hv, out);
}

/* A convex polygon by the scanline (bilinear) definition: at each scanline the attributes at
 * the crossings of the two edges, linear along each edge, then linear across the span. */
static void reference_polygon(const spanfx_design *d, const spanfx_stream *s, const spanfx_stream_float *f,
                              int64_t p, double *rgb, int32_t *prim_id, double *zbuf)
{
    const int64_t W = d->width, H = d->height, h = INT64_C(1) << d->subpixel_bits;
    const int64_t v0 = s->prim_offsets[p];
    const int n = (int)(s->prim_offsets[p + 1] - v0);
    const int mode = s->prim_shading[p];
    const int64_t nl = s->n_lights;
    int64_t X[16], Y[16], area = 0;
    for (int k = 0; k < n; k++) {
        X[k] = 2 * s->xq[v0 + k];
        Y[k] = 2 * s->yq[v0 + k];
    }
    for (int k = 0; k < n; k++) area += X[k] * Y[(k + 1) % n] - X[(k + 1) % n] * Y[k];
    if (area == 0) return;
    /* attribute vector per vertex: colour, or normal then L and H of every light */
    const int nat = mode == SPANFX_SHADE_PHONG ? 3 + 6 * (int)nl : 3, nz = nat + 1; /* z last */
    double A[16][4 + 6 * SPANFX_MAX_LIGHTS];
    for (int k = 0; k < n; k++) {
        const int64_t vk = v0 + k;
        for (int i = 0; i < 3; i++) A[k][i] = mode == SPANFX_SHADE_PHONG ? f->normal[vk * 3 + i] : f->color[vk * 3 + i];
        for (int64_t l = 0; mode == SPANFX_SHADE_PHONG && l < nl; l++)
            for (int i = 0; i < 3; i++) {
                A[k][3 + 6 * l + i] = f->vlight[(vk * nl + l) * 3 + i];
                A[k][6 + 6 * l + i] = f->vhalf[(vk * nl + l) * 3 + i];
            }
        A[k][nat] = zbuf ? f->z[vk] : 0.0;
    }
    ref_edge e[16];
    for (int k = 0; k < n; k++) {
        /* edges in the order that makes the doubled area positive: E > 0 inside (make_edge) */
        int a = area > 0 ? k : (k + 1) % n, b = area > 0 ? (k + 1) % n : k;
        e[k] = make_edge(X[a], Y[a], X[b], Y[b]);
    }
    int64_t xmin = X[0], xmax = X[0], ymin = Y[0], ymax = Y[0];
    for (int k = 1; k < n; k++) {
        xmin = X[k] < xmin ? X[k] : xmin;
        xmax = X[k] > xmax ? X[k] : xmax;
        ymin = Y[k] < ymin ? Y[k] : ymin;
        ymax = Y[k] > ymax ? Y[k] : ymax;
    }
    int64_t i0, i1, j0, j1;
    box_pixels(xmin, xmax, ymin, ymax, h, W, H, &i0, &i1, &j0, &j1);
    for (int64_t j = j0; j <= j1; j++) {
        const int64_t py = (2 * j + 1) * h;
        /* the two edges this scanline crosses (half-open in y), with their crossing and values */
        double cx[2], cv[2][4 + 6 * SPANFX_MAX_LIGHTS];
        int found = 0;
        for (int k = 0; k < n && found < 2; k++) {
            int a = k, b = (k + 1) % n;
            int64_t ya = Y[a], yb = Y[b];
            if (ya > yb) { int t = a; a = b; b = t; ya = Y[a]; yb = Y[b]; }
            if (!(ya <= py && py < yb)) continue;
            double t = (double)(py - ya) / (double)(yb - ya);
            cx[found] = (double)X[a] + t * (double)(X[b] - X[a]);
            for (int i = 0; i < nz; i++) cv[found][i] = A[a][i] + t * (A[b][i] - A[a][i]);
            found++;
        }
        if (found < 2) continue;
        const int L = cx[0] <= cx[1] ? 0 : 1, R = 1 - L;
        for (int64_t i = i0; i <= i1; i++) {
            const int64_t px = (2 * i + 1) * h;
            int inside = 1;
            for (int k = 0; k < n && inside; k++) {
                int64_t ev = edge_eval(&e[k], px, py);
                if (ev < 0 || (ev == 0 && !e[k].tie_in)) inside = 0;
            }
            if (!inside) continue;
            double g = cx[R] > cx[L] ? ((double)px - cx[L]) / (cx[R] - cx[L]) : 0.0;
            double val[4 + 6 * SPANFX_MAX_LIGHTS], lv[3 * SPANFX_MAX_LIGHTS], hv[3 * SPANFX_MAX_LIGHTS];
            for (int q = 0; q < nz; q++) val[q] = cv[L][q] + g * (cv[R][q] - cv[L][q]);
            if (!depth_pass(d, val[nat], zbuf ? zbuf + j * W + i : NULL)) continue;
            for (int64_t l = 0; l < nl; l++)
                for (int q = 0; q < 3; q++) {
                    lv[l * 3 + q] = f->light[l * 3 + q];
                    hv[l * 3 + q] = f->half[l * 3 + q];
                }
            for (int64_t l = 0; mode == SPANFX_SHADE_PHONG && l < nl; l++)
                if (s->light_interp[l]) {
                    unit3(val + 3 + 6 * l, lv + l * 3);
                    unit3(val + 6 + 6 * l, hv + l * 3);
                }
            shade_pixel(d, s, f, p, mode, val, lv, hv, rgb + (j * W + i) * 3);
            prim_id[j * W + i] = (int32_t)p;
        }
    }
}

int spanfx_reference(const spanfx_design *d, const spanfx_stream *s, const spanfx_stream_float *f, double *rgb,
                     int32_t *prim_id, char *err, size_t errlen)
{
    if (spanfx_design_check(d, err, errlen) != 0) return -1;
    if (spanfx_stream_check(d, s, err, errlen) != 0) return -1;
    /* visibility by exact depth where the chip has a depth unit, else by stream order like it */
    spanfx_presence pr;
    spanfx_chip_presence(d, s, &pr);
    if (spanfx_stream_check_depth(d, s, &pr, err, errlen) != 0) return -1;
    const int64_t W = d->width, H = d->height;
    const int64_t h = INT64_C(1) << d->subpixel_bits;
    memset(rgb, 0, (size_t)(W * H * 3) * sizeof *rgb);
    double *zbuf = NULL;
    if (pr.depth) {
        zbuf = malloc((size_t)(W * H) * sizeof *zbuf);
        if (!zbuf) {
            snprintf(err, errlen, "reference: out of memory for the depth buffer");
            return -1;
        }
        const double clear = d->depth_func == 2 || d->depth_func == 3 ? -1.0 : 2.0;
        for (int64_t k = 0; k < W * H; k++) zbuf[k] = clear;
    }
    for (int64_t k = 0; k < W * H; k++) prim_id[k] = -1;

    for (int64_t p = 0; p < s->n_prims; p++) {
        if (s->prim_offsets[p + 1] - s->prim_offsets[p] > 3) {
            reference_polygon(d, s, f, p, rgb, prim_id, zbuf);
            continue;
        }
        int64_t v[3] = {s->prim_offsets[p], s->prim_offsets[p] + 1, s->prim_offsets[p] + 2};
        int64_t x[3], y[3];
        for (int k = 0; k < 3; k++) {
            x[k] = 2 * s->xq[v[k]];
            y[k] = 2 * s->yq[v[k]];
        }
        int64_t area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]);
        if (area == 0) continue;
        if (area < 0) {
            int64_t t;
            t = x[1]; x[1] = x[2]; x[2] = t;
            t = y[1]; y[1] = y[2]; y[2] = t;
            t = v[1]; v[1] = v[2]; v[2] = t;
            area = -area;
        }
        /* Edge k is opposite vertex k, so E_k / area is vertex k's barycentric weight. */
        ref_edge e[3] = {make_edge(x[1], y[1], x[2], y[2]), make_edge(x[2], y[2], x[0], y[0]),
                         make_edge(x[0], y[0], x[1], y[1])};
        const double inv_area = 1.0 / (double)area;
        const int mode = s->prim_shading[p];
        int64_t i0, i1, j0, j1;
        box_pixels(min3(x[0], x[1], x[2]), max3(x[0], x[1], x[2]), min3(y[0], y[1], y[2]), max3(y[0], y[1], y[2]), h,
                   W, H, &i0, &i1, &j0, &j1);
        double av[3][3]; /* the vertices' colours or normals */
        const double *attr = mode == SPANFX_SHADE_GOURAUD ? f->color : f->normal;
        for (int k = 0; k < 3; k++)
            for (int ch = 0; ch < 3; ch++) av[k][ch] = mode == SPANFX_SHADE_FLAT ? 0.0 : attr[v[k] * 3 + ch];
        /* a Phong triangle whose lights are all frame constants shades whole rows (phong_row) */
        ref_material rm;
        const int rm_ok = mode == SPANFX_SHADE_PHONG && ref_material_of(s, f, d, s->prim_material[p], &rm);
        for (int64_t j = j0; j <= j1; j++) {
            const int64_t py = (2 * j + 1) * h;
            int64_t lo = i0, hi = i1;
            for (int k = 0; k < 3; k++) edge_columns(&e[k], py, h, &lo, &hi);
            int64_t ev[3];
            for (int k = 0; k < 3; k++) ev[k] = edge_eval(&e[k], (2 * lo + 1) * h, py);
            if ((mode == SPANFX_SHADE_GOURAUD || (mode == SPANFX_SHADE_PHONG && rm_ok)) && !zbuf) {
                if (hi >= lo) {
                    const double ev0[3] = {(double)ev[0], (double)ev[1], (double)ev[2]};
                    const double step[3] = {(double)(2 * h * e[0].dy), (double)(2 * h * e[1].dy),
                                            (double)(2 * h * e[2].dy)};
                    if (mode == SPANFX_SHADE_GOURAUD)
                        gouraud_row(ev0, step, av, inv_area, hi - lo + 1, rgb + (j * W + lo) * 3,
                                    prim_id + j * W + lo, (int32_t)p);
                    else
                        phong_row(ev0, step, av, inv_area, hi - lo + 1, &rm, rgb + (j * W + lo) * 3,
                                  prim_id + j * W + lo, (int32_t)p);
                }
                continue;
            }
            for (int64_t i = lo; i <= hi; i++) {
                if (i > lo)
                    for (int k = 0; k < 3; k++) ev[k] -= 2 * h * e[k].dy; /* E at the next centre */
                double w[3]; /* barycentric weights */
                for (int k = 0; k < 3; k++) w[k] = (double)ev[k] * inv_area;
                if (zbuf) {
                    double z = 0.0;
                    for (int k = 0; k < 3; k++) z += w[k] * f->z[v[k]];
                    if (!depth_pass(d, z, zbuf + j * W + i)) continue;
                }
                double *out = rgb + (j * W + i) * 3;
                double val[3];
                for (int ch = 0; ch < 3; ch++) {
                    if (mode == SPANFX_SHADE_FLAT) {
                        val[ch] = f->flat[p * 3 + ch];
                        continue;
                    }
                    double acc = 0.0;
                    for (int k = 0; k < 3; k++) acc += w[k] * av[k][ch];
                    val[ch] = acc;
                }
                if (mode == SPANFX_SHADE_PHONG) {
                    double un[3], pl[SPANFX_MAX_LIGHTS * 3], ph[SPANFX_MAX_LIGHTS * 3];
                    unit3(val, un);
                    const int64_t nl = s->n_lights;
                    for (int64_t l = 0; l < nl; l++) {
                        if (!s->light_interp[l]) {
                            for (int q = 0; q < 3; q++) {
                                pl[l * 3 + q] = f->light[l * 3 + q];
                                ph[l * 3 + q] = f->half[l * 3 + q];
                            }
                            continue;
                        }
                        double a[3] = {0, 0, 0}, b[3] = {0, 0, 0};
                        for (int k = 0; k < 3; k++)
                            for (int q = 0; q < 3; q++) {
                                a[q] += w[k] * f->vlight[(v[k] * nl + l) * 3 + q];
                                b[q] += w[k] * f->vhalf[(v[k] * nl + l) * 3 + q];
                            }
                        unit3(a, pl + l * 3);
                        unit3(b, ph + l * 3);
                    }
                    phong_shade(d, s, f, s->prim_material[p], un, pl, ph, out);
                } else {
                    for (int ch = 0; ch < 3; ch++) out[ch] = val[ch];
                }
                prim_id[j * W + i] = (int32_t)p;
            }
        }
    }
    free(zbuf);
    return 0;
}
