/* reference.c: the double-precision reference renderer (contract in spanfx.h).
 *
 * A separate code path from the model, written from the mathematical definition, that takes
 * nothing from rtl_model/ but the plain types of the design point and the stream: for every
 * pixel centre of a primitive's bounding box, the edge functions are evaluated exactly in
 * integers on the quantised positions (doubled units, pixel centre (2i+1)h, h = 2^subpixel_bits),
 * a centre on an edge is inside only for left edges and top edges, and the colour is the
 * barycentric combination of the float vertex values (triangles) or the scanline (bilinear)
 * combination along the two crossed edges (convex polygons). Visibility is its own decision:
 * exact z against a double z-buffer when the design asks for a depth test, or when (depth_test
 * auto) two primitives cover a common pixel centre by this file's coverage; later primitives
 * overwrite earlier ones otherwise.
 *
 * Interpolation. Affine in screen space (interp = affine): the weights are the screen-space ones.
 * Perspective-correct (interp = perspective): each vertex's attributes are weighted by its float
 * 1/w as well and the sum divided by the same combination of the 1/w, so that an attribute is
 * linear in eye space; depth is not (window z is affine in screen space).
 */
#include "spanfx.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The design point's encodings this file reads (design.h's field table): depth_test 0 off,
 * 1 on, 2 auto; depth_func 0 less .. 4 always; shade_model 1 Phong (R.V)^n, else Blinn. */
enum { REF_DEPTH_OFF = 0, REF_DEPTH_ON = 1, REF_DEPTH_AUTO = 2 };
enum { REF_MAX_LIGHTS = 4, REF_MAX_VERTS = 16, REF_MAX_ATTR = 5 + 6 * REF_MAX_LIGHTS };
enum { REF_INTERP_PERSPECTIVE = 1 };

#if defined(__GNUC__) || defined(__clang__)
#define REF_INLINE static inline __attribute__((always_inline))
#else
#define REF_INLINE static inline
#endif

/* Row loops built for the baseline, AVX2 and AVX-512, picked at load time; IEEE operations
 * without contraction (ISO C mode), so each version computes the same doubles. One version under
 * the conditions of SPANFX_VECTORISED (rtl_model/fixed.h). */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__) && !defined(SPANFX_PORTABLE) && \
    !defined(__AVX__) && !defined(__SANITIZE_THREAD__)
#define REF_VECTORISED __attribute__((target_clones("default", "arch=x86-64-v3", "arch=x86-64-v4")))
#else
#define REF_VECTORISED
#endif

/* floor(a / b) and ceil(a / b) for b > 0 (C's / truncates toward zero). */
static int64_t div_floor(int64_t a, int64_t b)
{
    const int64_t q = a / b;
    return (a % b != 0 && a < 0) ? q - 1 : q;
}

static int64_t div_ceil(int64_t a, int64_t b)
{
    const int64_t q = a / b;
    return (a % b != 0 && a > 0) ? q + 1 : q;
}

/* v scaled to unit length, or the zero vector for a zero v; returns |v|. */
static double unit3(const double v[3], double out[3])
{
    const double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int i = 0; i < 3; i++) out[i] = len > 0.0 ? v[i] / len : 0.0;
    return len;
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

/* The frame: what every primitive reads. */
typedef struct ref_frame {
    const spanfx_design *d;
    const spanfx_stream *s;
    const spanfx_stream_float *f;
    int64_t W, H, h;           /* frame, half a pixel in doubled units */
    double *rgb;
    int32_t *ids;
    double *zbuf;              /* NULL: stream order */
    float *aux;                /* NULL, or per pixel the shading inputs (spanfx_reference_info) */
    int aux_stride;
    int persp;                 /* perspective-correct: prim_attributes weights by 1/w, slot nat + 1 */
} ref_frame;

/* Phong shading of a unit normal n (the model of shader.h, in double, exact power); pl, ph:
 * per-pixel unit L and H of each light (n_lights x 3), llen, hlen their lengths before
 * normalisation (1 for frame constants). Writes the pixel's shading inputs to aux when given. */
static void phong_shade(const ref_frame *fr, int64_t m, const double n[3], double nlen, const double *pl,
                        const double *ph, const double *llen, const double *hlen, double out[3], float *aux)
{
    const spanfx_stream *s = fr->s;
    const spanfx_stream_float *f = fr->f;
    const int64_t nl = s->n_lights;
    const int shin = s->mat_shininess[m];
    if (aux) aux[0] = (float)nlen;
    for (int ch = 0; ch < 3; ch++) out[ch] = f->mat_ambient[m * 3 + ch];
    for (int64_t k = 0; k < nl; k++) {
        const double *L = pl + k * 3, *H = ph + k * 3;
        const double ndl = n[0] * L[0] + n[1] * L[1] + n[2] * L[2];
        const double x = fr->d->shade_model == 1 ? 2.0 * ndl * n[2] - L[2] : n[0] * H[0] + n[1] * H[1] + n[2] * H[2];
        if (aux) {
            aux[1 + 4 * k] = (float)ndl;
            aux[2 + 4 * k] = (float)x;
            aux[3 + 4 * k] = (float)llen[k];
            aux[4 + 4 * k] = (float)hlen[k];
        }
        if (ndl <= 0.0) continue;
        const double spec = x > 0.0 ? ipow(x, shin) : 0.0;
        for (int ch = 0; ch < 3; ch++)
            out[ch] += f->mat_diffuse[(m * nl + k) * 3 + ch] * ndl + f->mat_specular[(m * nl + k) * 3 + ch] * spec;
    }
}

/* E_ab(p) = (b.x - a.x)(p.y - a.y) - (b.y - a.y)(p.x - a.x); positive inside a primitive whose
 * doubled area is positive. A centre on the edge counts iff the interior lies toward +x
 * (dy < 0) or, for a horizontal edge, toward +y (dx > 0): the top-left rule. An edge between two
 * equal vertices (a repeated vertex) bounds nothing. */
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

/* The columns [*lo, *hi] of row centre py inside edge e, among [*lo, *hi]: E(i) at the centre
 * (2i+1)h is linear in i, so the inside test (E >= 0, or > 0 without the tie) bounds i on one
 * side, found by exact division; the same pixels as testing each centre. */
static void edge_columns(const ref_edge *e, int64_t py, int64_t h, int64_t *lo, int64_t *hi)
{
    if (e->dx == 0 && e->dy == 0) return;
    const int64_t t = e->tie_in ? 0 : 1;
    const int64_t B = e->dx * (py - e->ay) - e->dy * (h - e->ax); /* E(i) = B - dy 2h i */
    const int64_t st = 2 * h * e->dy;
    if (st == 0) {
        if (B < t) *hi = *lo - 1;
        return;
    }
    if (st < 0) {
        const int64_t m = div_ceil(t - B, -st);
        if (m > *lo) *lo = m;
    } else {
        const int64_t m = div_floor(B - t, st);
        if (m < *hi) *hi = m;
    }
}

/* A primitive's outline: doubled vertex positions, its edges oriented so that E > 0 inside, and
 * the pixel box its centres can fall in. */
typedef struct ref_prim {
    int n;
    int64_t X[REF_MAX_VERTS], Y[REF_MAX_VERTS];
    int64_t area;              /* doubled shoelace area of the doubled positions */
    ref_edge e[REF_MAX_VERTS];
    int64_t i0, i1, j0, j1;    /* columns and rows, clipped to the frame (empty when i0 > i1) */
} ref_prim;

static int prim_outline(const ref_frame *fr, int64_t p, ref_prim *g)
{
    const spanfx_stream *s = fr->s;
    const int64_t v0 = s->prim_offsets[p], h = fr->h;
    g->n = (int)(s->prim_offsets[p + 1] - v0);
    g->area = 0;
    for (int k = 0; k < g->n; k++) {
        g->X[k] = 2 * s->xq[v0 + k];
        g->Y[k] = 2 * s->yq[v0 + k];
    }
    for (int k = 0; k < g->n; k++) {
        const int b = (k + 1) % g->n;
        g->area += g->X[k] * g->Y[b] - g->X[b] * g->Y[k];
    }
    if (g->area == 0) return 0;
    int64_t xmin = g->X[0], xmax = g->X[0], ymin = g->Y[0], ymax = g->Y[0];
    for (int k = 0; k < g->n; k++) {
        const int a = g->area > 0 ? k : (k + 1) % g->n, b = g->area > 0 ? (k + 1) % g->n : k;
        g->e[k] = make_edge(g->X[a], g->Y[a], g->X[b], g->Y[b]);
        xmin = g->X[k] < xmin ? g->X[k] : xmin;
        xmax = g->X[k] > xmax ? g->X[k] : xmax;
        ymin = g->Y[k] < ymin ? g->Y[k] : ymin;
        ymax = g->Y[k] > ymax ? g->Y[k] : ymax;
    }
    g->i0 = div_floor(xmin - h, 2 * h);
    g->i1 = div_ceil(xmax - h, 2 * h);
    g->j0 = div_floor(ymin - h, 2 * h);
    g->j1 = div_ceil(ymax - h, 2 * h);
    if (g->i0 < 0) g->i0 = 0;
    if (g->j0 < 0) g->j0 = 0;
    if (g->i1 > fr->W - 1) g->i1 = fr->W - 1;
    if (g->j1 > fr->H - 1) g->j1 = fr->H - 1;
    return 1;
}

/* The covered columns [*lo, *hi] of row j (empty when *lo > *hi). */
static void row_span(const ref_frame *fr, const ref_prim *g, int64_t j, int64_t *lo, int64_t *hi)
{
    const int64_t py = (2 * j + 1) * fr->h;
    *lo = g->i0;
    *hi = g->i1;
    for (int k = 0; k < g->n && *lo <= *hi; k++) edge_columns(&g->e[k], py, fr->h, lo, hi);
}

/* 1 when two primitives cover a common pixel centre, by this file's coverage; -1 without memory. */
static int ref_overlaps(const ref_frame *fr)
{
    const int64_t wpr = (fr->W + 63) / 64;
    uint64_t *bits = calloc((size_t)(wpr * fr->H), sizeof *bits);
    if (!bits) return -1;
    int hit = 0;
    ref_prim g;
    for (int64_t p = 0; p < fr->s->n_prims && !hit; p++) {
        if (!prim_outline(fr, p, &g)) continue;
        for (int64_t j = g.j0; j <= g.j1 && !hit; j++) {
            int64_t lo, hi;
            row_span(fr, &g, j, &lo, &hi);
            uint64_t *row = bits + j * wpr;
            for (int64_t i = lo; i <= hi && !hit; i++) {
                const uint64_t bit = UINT64_C(1) << (i & 63);
                hit = (row[i >> 6] & bit) != 0;
                row[i >> 6] |= bit;
            }
        }
    }
    free(bits);
    return hit;
}

/* Gouraud pixels of a row without a depth test, columns lo .. lo + n - 1 (row_value: the
 * attribute at column lo + t): each value depends on its column alone, so the row is a loop
 * without branches that vectorises. Edge values are
 * integers below 2^53 (doubled subpixel coordinates squared), exact in double, so ev0 - t step
 * is the integer a pixel-at-a-time walk reaches and the weights and sums are the same doubles;
 * without contraction (ISO C mode), a vector multiply and add round as the scalar ones. */
REF_INLINE void row_value(const double ev0[3], const double step[3], const double av[3][3], double inv_area,
                          double t, double v[3])
{
    const double w0 = (ev0[0] - t * step[0]) * inv_area, w1 = (ev0[1] - t * step[1]) * inv_area,
                 w2 = (ev0[2] - t * step[2]) * inv_area;
    for (int i = 0; i < 3; i++) v[i] = 0.0 + w0 * av[0][i] + w1 * av[1][i] + w2 * av[2][i];
}

REF_VECTORISED static void gouraud_row(const double ev0[3], const double step[3], const double av[3][3],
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
    double ambient[3], diffuse[REF_MAX_LIGHTS][3], specular[REF_MAX_LIGHTS][3];
    double L[REF_MAX_LIGHTS][3], H[REF_MAX_LIGHTS][3];
    int n_lights, shininess, phong;
} ref_material;

REF_VECTORISED static void phong_row(const double ev0[3], const double step[3], const double av[3][3],
                                     double inv_area, int64_t n, const ref_material *rm, double *out,
                                     int32_t *ids, int32_t p, float *aux, int stride)
{
    enum { B = 256 };
    double un[3][B], acc[3][B], ndl[B], pw[B], b[B], len[B];
    for (int64_t t0 = 0; t0 < n; t0 += B) {
        const int m = (int)(n - t0 < B ? n - t0 : B);
        for (int t = 0; t < m; t++) {
            double v[3];
            row_value(ev0, step, av, inv_area, (double)(t0 + t), v);
            len[t] = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            for (int i = 0; i < 3; i++) un[i][t] = len[t] > 0.0 ? v[i] / len[t] : 0.0;
        }
        if (aux)
            for (int t = 0; t < m; t++) aux[(t0 + t) * stride] = (float)len[t];
        for (int ch = 0; ch < 3; ch++)
            for (int t = 0; t < m; t++) acc[ch][t] = rm->ambient[ch];
        for (int k = 0; k < rm->n_lights; k++) {
            const double *L = rm->L[k], *H = rm->H[k];
            for (int t = 0; t < m; t++) {
                ndl[t] = un[0][t] * L[0] + un[1][t] * L[1] + un[2][t] * L[2];
                const double x = rm->phong ? 2.0 * ndl[t] * un[2][t] - L[2]
                                           : un[0][t] * H[0] + un[1][t] * H[1] + un[2][t] * H[2];
                if (aux) {
                    float *a = aux + (t0 + t) * stride + 1 + 4 * k;
                    a[0] = (float)ndl[t];
                    a[1] = (float)x;
                    a[2] = a[3] = 1.0f;
                }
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
static int ref_material_of(const ref_frame *fr, int64_t m, ref_material *rm)
{
    const spanfx_stream *s = fr->s;
    const spanfx_stream_float *f = fr->f;
    const int64_t nl = s->n_lights;
    for (int64_t k = 0; k < nl; k++)
        if (s->light_interp[k]) return 0;
    rm->n_lights = (int)nl;
    rm->shininess = s->mat_shininess[m];
    rm->phong = fr->d->shade_model == 1;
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

/* The depth test on exact z (design depth_func) against the double z-buffer, which it updates;
 * without one every fragment passes. */
static int depth_pass(const ref_frame *fr, double z, int64_t pix)
{
    if (!fr->zbuf) return 1;
    double *zb = fr->zbuf + pix;
    const int fn = fr->d->depth_func;
    const int pass = fn == 0 ? z < *zb : fn == 1 ? z <= *zb : fn == 2 ? z > *zb : fn == 3 ? z >= *zb : 1;
    if (pass) *zb = z;
    return pass;
}

/* A pixel of primitive p from its interpolated attribute vector val: colour, or the normal
 * then L and H of each light (interpolated lights only) for Phong. */
static void shade_pixel(const ref_frame *fr, int64_t p, const double *val, int64_t pix)
{
    const spanfx_stream *s = fr->s;
    const int mode = s->prim_shading[p];
    double *out = fr->rgb + pix * 3;
    if (mode != SPANFX_SHADE_PHONG) {
        for (int ch = 0; ch < 3; ch++) out[ch] = mode == SPANFX_SHADE_FLAT ? fr->f->flat[p * 3 + ch] : val[ch];
        return;
    }
    const int64_t nl = s->n_lights;
    double un[3], lv[3 * REF_MAX_LIGHTS], hv[3 * REF_MAX_LIGHTS], llen[REF_MAX_LIGHTS], hlen[REF_MAX_LIGHTS];
    const double nlen = unit3(val, un);
    for (int64_t l = 0; l < nl; l++) {
        if (s->light_interp[l]) {
            llen[l] = unit3(val + 3 + 6 * l, lv + l * 3);
            hlen[l] = unit3(val + 6 + 6 * l, hv + l * 3);
            continue;
        }
        llen[l] = hlen[l] = 1.0;
        for (int q = 0; q < 3; q++) {
            lv[l * 3 + q] = fr->f->light[l * 3 + q];
            hv[l * 3 + q] = fr->f->half[l * 3 + q];
        }
    }
    phong_shade(fr, s->prim_material[p], un, nlen, lv, hv, llen, hlen, out,
                fr->aux ? fr->aux + pix * fr->aux_stride : NULL);
}

/* Per vertex of primitive p, its attribute vector (colour, or the normal then L and H of each
 * light for Phong) and z: A[k][0 .. nat), A[k][nat]. Perspective-correct, the attributes are
 * multiplied by the vertex's 1/w and A[k][nat + 1] holds the 1/w: after interpolation,
 * persp_divide turns the sums back into attributes. Returns nat. */
static int prim_attributes(const ref_frame *fr, int64_t p, double A[REF_MAX_VERTS][REF_MAX_ATTR])
{
    const spanfx_stream *s = fr->s;
    const spanfx_stream_float *f = fr->f;
    const int64_t v0 = s->prim_offsets[p], nl = s->n_lights;
    const int n = (int)(s->prim_offsets[p + 1] - v0), mode = s->prim_shading[p];
    const int nat = mode == SPANFX_SHADE_PHONG ? 3 + 6 * (int)nl : 3;
    for (int k = 0; k < n; k++) {
        const int64_t vk = v0 + k;
        for (int i = 0; i < 3; i++)
            A[k][i] = mode == SPANFX_SHADE_PHONG ? f->normal[vk * 3 + i]
                      : mode == SPANFX_SHADE_GOURAUD ? f->color[vk * 3 + i] : 0.0;
        for (int64_t l = 0; mode == SPANFX_SHADE_PHONG && l < nl; l++)
            for (int i = 0; i < 3; i++) {
                A[k][3 + 6 * l + i] = s->light_interp[l] ? f->vlight[(vk * nl + l) * 3 + i] : 0.0;
                A[k][6 + 6 * l + i] = s->light_interp[l] ? f->vhalf[(vk * nl + l) * 3 + i] : 0.0;
            }
        A[k][nat] = fr->zbuf ? f->z[vk] : 0.0;
        A[k][nat + 1] = 1.0;
        if (fr->persp && mode != SPANFX_SHADE_FLAT) {
            const double q = f->invw[vk];
            for (int i = 0; i < nat; i++) A[k][i] *= q;
            A[k][nat + 1] = q;
        }
    }
    return nat;
}

/* The interpolated attributes of a pixel, from their 1/w-weighted sums (slot nat + 1: the 1/w). */
static void persp_divide(const ref_frame *fr, double *val, int nat)
{
    if (!fr->persp) return;
    for (int i = 0; i < nat; i++) val[i] /= val[nat + 1];
}

/* A convex polygon by the scanline (bilinear) definition: at each scanline the attributes at
 * the crossings of the two edges, linear along each edge, then linear across the span. */
static void reference_polygon(const ref_frame *fr, int64_t p, const ref_prim *g)
{
    const int64_t W = fr->W, h = fr->h;
    const int n = g->n;
    double A[REF_MAX_VERTS][REF_MAX_ATTR];
    const int nat = prim_attributes(fr, p, A), nz = nat + 2;
    for (int64_t j = g->j0; j <= g->j1; j++) {
        int64_t lo, hi;
        row_span(fr, g, j, &lo, &hi);
        if (lo > hi) continue;
        const int64_t py = (2 * j + 1) * h;
        /* the two edges this scanline crosses (half-open in y), with their crossing and values */
        double cx[2], cv[2][REF_MAX_ATTR];
        int found = 0;
        for (int k = 0; k < n && found < 2; k++) {
            int a = k, b = (k + 1) % n;
            if (g->Y[a] > g->Y[b]) { const int t = a; a = b; b = t; }
            if (!(g->Y[a] <= py && py < g->Y[b])) continue;
            const double t = (double)(py - g->Y[a]) / (double)(g->Y[b] - g->Y[a]);
            cx[found] = (double)g->X[a] + t * (double)(g->X[b] - g->X[a]);
            for (int i = 0; i < nz; i++) cv[found][i] = A[a][i] + t * (A[b][i] - A[a][i]);
            found++;
        }
        if (found < 2) continue;
        const int L = cx[0] <= cx[1] ? 0 : 1, R = 1 - L;
        for (int64_t i = lo; i <= hi; i++) {
            const double px = (double)((2 * i + 1) * h);
            const double t = cx[R] > cx[L] ? (px - cx[L]) / (cx[R] - cx[L]) : 0.0;
            double val[REF_MAX_ATTR];
            for (int q = 0; q < nz; q++) val[q] = cv[L][q] + t * (cv[R][q] - cv[L][q]);
            persp_divide(fr, val, nat);
            if (!depth_pass(fr, val[nat], j * W + i)) continue;
            shade_pixel(fr, p, val, j * W + i);
            fr->ids[j * W + i] = (int32_t)p;
        }
    }
}

static void reference_triangle(const ref_frame *fr, int64_t p, const ref_prim *g)
{
    const spanfx_stream *s = fr->s;
    const int64_t W = fr->W, h = fr->h;
    /* vertex k opposite edge k, in the orientation of positive area: E_k / area is vertex k's
     * barycentric weight */
    const int pos = g->area > 0;
    const int64_t x[3] = {g->X[0], g->X[pos ? 1 : 2], g->X[pos ? 2 : 1]};
    const int64_t y[3] = {g->Y[0], g->Y[pos ? 1 : 2], g->Y[pos ? 2 : 1]};
    const ref_edge e[3] = {make_edge(x[1], y[1], x[2], y[2]), make_edge(x[2], y[2], x[0], y[0]),
                           make_edge(x[0], y[0], x[1], y[1])};
    const int64_t area = pos ? g->area : -g->area;
    const double inv_area = 1.0 / (double)area; /* the edge functions sum to it */
    const int mode = s->prim_shading[p];
    double Av[REF_MAX_VERTS][REF_MAX_ATTR], av[3][3];
    const int nat = prim_attributes(fr, p, Av);
    const int idx[3] = {0, pos ? 1 : 2, pos ? 2 : 1};
    for (int k = 0; k < 3; k++)
        for (int ch = 0; ch < 3; ch++) av[k][ch] = Av[idx[k]][ch];
    /* a Phong triangle whose lights are all frame constants shades whole rows (phong_row) */
    ref_material rm;
    const int rm_ok = mode == SPANFX_SHADE_PHONG && ref_material_of(fr, s->prim_material[p], &rm);
    for (int64_t j = g->j0; j <= g->j1; j++) {
        const int64_t py = (2 * j + 1) * h;
        int64_t lo = g->i0, hi = g->i1;
        for (int k = 0; k < 3; k++) edge_columns(&e[k], py, h, &lo, &hi);
        if (hi < lo) continue;
        int64_t ev[3];
        for (int k = 0; k < 3; k++) ev[k] = edge_eval(&e[k], (2 * lo + 1) * h, py);
        if ((mode == SPANFX_SHADE_GOURAUD || rm_ok) && !fr->zbuf && !fr->persp) {
            const double ev0[3] = {(double)ev[0], (double)ev[1], (double)ev[2]};
            const double step[3] = {(double)(2 * h * e[0].dy), (double)(2 * h * e[1].dy), (double)(2 * h * e[2].dy)};
            if (mode == SPANFX_SHADE_GOURAUD)
                gouraud_row(ev0, step, av, inv_area, hi - lo + 1, fr->rgb + (j * W + lo) * 3, fr->ids + j * W + lo,
                            (int32_t)p);
            else
                phong_row(ev0, step, av, inv_area, hi - lo + 1, &rm, fr->rgb + (j * W + lo) * 3,
                          fr->ids + j * W + lo, (int32_t)p, fr->aux ? fr->aux + (j * W + lo) * fr->aux_stride : NULL,
                          fr->aux_stride);
            continue;
        }
        for (int64_t i = lo; i <= hi; i++) {
            if (i > lo)
                for (int k = 0; k < 3; k++) ev[k] -= 2 * h * e[k].dy; /* E at the next centre */
            double w[3]; /* barycentric weights */
            for (int k = 0; k < 3; k++) w[k] = (double)ev[k] * inv_area;
            double val[REF_MAX_ATTR];
            for (int q = 0; q <= nat + 1; q++) {
                double acc = 0.0;
                for (int k = 0; k < 3; k++) acc += w[k] * Av[idx[k]][q];
                val[q] = acc;
            }
            persp_divide(fr, val, nat);
            if (!depth_pass(fr, val[nat], j * W + i)) continue;
            shade_pixel(fr, p, val, j * W + i);
            fr->ids[j * W + i] = (int32_t)p;
        }
    }
}

/* The structure the reference relies on; the model checks the formats of the codes itself. */
static int ref_check(const spanfx_design *d, const spanfx_stream *s, char *err, size_t errlen)
{
    if (d->width < 1 || d->width > 8192 || d->height < 1 || d->height > 8192 || d->subpixel_bits < 0 ||
        d->subpixel_bits > 8) {
        snprintf(err, errlen, "design: frame %dx%d at %d subpixel bits outside 1..8192 and 0..8", (int)d->width,
                 (int)d->height, (int)d->subpixel_bits);
        return -1;
    }
    if (s->n_prims < 0 || s->n_verts < 0 || s->prim_offsets[0] != 0 || s->prim_offsets[s->n_prims] != s->n_verts) {
        snprintf(err, errlen, "stream: prim_offsets must run from 0 to n_verts = %lld", (long long)s->n_verts);
        return -1;
    }
    if (s->n_lights < 0 || s->n_lights > REF_MAX_LIGHTS) {
        snprintf(err, errlen, "stream: %lld lights; it takes 0 to %d", (long long)s->n_lights, REF_MAX_LIGHTS);
        return -1;
    }
    /* |doubled position| < 2^25: edge products stay below 2^52, exact in double too */
    const int64_t lim = INT64_C(1) << 24;
    for (int64_t v = 0; v < s->n_verts; v++)
        if (s->xq[v] <= -lim || s->xq[v] >= lim || s->yq[v] <= -lim || s->yq[v] >= lim) {
            snprintf(err, errlen, "stream: vertex %lld at (%lld, %lld) beyond 2^24 subpixel units", (long long)v,
                     (long long)s->xq[v], (long long)s->yq[v]);
            return -1;
        }
    for (int64_t p = 0; p < s->n_prims; p++) {
        const int64_t n = s->prim_offsets[p + 1] - s->prim_offsets[p];
        if (n < 3 || n > REF_MAX_VERTS || s->prim_shading[p] > SPANFX_SHADE_PHONG) {
            snprintf(err, errlen, "stream: primitive %lld has %lld vertices and shading %d; it takes 3 to %d and 0 to 2",
                     (long long)p, (long long)n, (int)s->prim_shading[p], REF_MAX_VERTS);
            return -1;
        }
        if (s->prim_shading[p] == SPANFX_SHADE_PHONG &&
            (s->prim_material[p] < 0 || s->prim_material[p] >= s->n_materials)) {
            snprintf(err, errlen, "stream: primitive %lld has material %d of %lld", (long long)p,
                     (int)s->prim_material[p], (long long)s->n_materials);
            return -1;
        }
    }
    return 0;
}

int spanfx_reference_aux(const spanfx_design *d, const spanfx_stream *s, const spanfx_stream_float *f, double *rgb,
                         int32_t *prim_id, spanfx_reference_info *aux, char *err, size_t errlen)
{
    if (ref_check(d, s, err, errlen) != 0) return -1;
    ref_frame fr = {d, s, f, d->width, d->height, INT64_C(1) << d->subpixel_bits, rgb, prim_id, NULL, NULL, 0,
                    d->interp == REF_INTERP_PERSPECTIVE};
    if (fr.persp && !f->invw && s->n_verts > 0) {
        snprintf(err, errlen, "stream: no vertex 1/w (invw) for interp = perspective");
        return -1;
    }
    for (int64_t v = 0; fr.persp && v < s->n_verts; v++)
        if (!(f->invw[v] > 0.0) || !isfinite(f->invw[v])) {
            snprintf(err, errlen, "stream: invw[%lld] = %g; 1/w must be positive and finite", (long long)v, f->invw[v]);
            return -1;
        }
    const int64_t npix = fr.W * fr.H;
    if (aux && aux->shade) {
        fr.aux = aux->shade;
        fr.aux_stride = 1 + 4 * (int)s->n_lights;
        memset(fr.aux, 0, (size_t)(npix * fr.aux_stride) * sizeof *fr.aux);
    }
    int depth = d->depth_test == REF_DEPTH_ON;
    if (d->depth_test == REF_DEPTH_AUTO) {
        /* without memory for the check, resolve by depth: the right picture either way */
        const int o = ref_overlaps(&fr);
        depth = o != 0;
    }
    if (aux) aux->depth = depth;
    if (depth && !f->z && s->n_verts > 0) {
        snprintf(err, errlen, "stream: no window depth (z) for the depth test");
        return -1;
    }
    memset(rgb, 0, (size_t)(npix * 3) * sizeof *rgb);
    if (depth) {
        fr.zbuf = malloc((size_t)npix * sizeof *fr.zbuf);
        if (!fr.zbuf) {
            snprintf(err, errlen, "reference: out of memory for the depth buffer");
            return -1;
        }
        const double clear = d->depth_func == 2 || d->depth_func == 3 ? -1.0 : 2.0;
        for (int64_t k = 0; k < npix; k++) fr.zbuf[k] = clear;
    }
    for (int64_t k = 0; k < npix; k++) prim_id[k] = -1;
    ref_prim g;
    for (int64_t p = 0; p < s->n_prims; p++) {
        if (!prim_outline(&fr, p, &g)) continue;
        if (g.n > 3)
            reference_polygon(&fr, p, &g);
        else
            reference_triangle(&fr, p, &g);
    }
    free(fr.zbuf);
    return 0;
}

int spanfx_reference(const spanfx_design *d, const spanfx_stream *s, const spanfx_stream_float *f, double *rgb,
                     int32_t *prim_id, char *err, size_t errlen)
{
    return spanfx_reference_aux(d, s, f, rgb, prim_id, NULL, err, errlen);
}
