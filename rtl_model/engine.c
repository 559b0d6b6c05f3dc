/* engine.c: the span engine pipeline (contract in engine.h, cycle model in cycles.h). */
#if defined(__linux__)
#define _GNU_SOURCE /* sched_getcpu, sched_setaffinity: frame_threads */
#endif
#include "engine.h"

#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include "area.h"
#include "cycles.h"
#include "depth.h"
#include "edgewalk.h"
#include "normalise.h"
#include "persp.h"
#include "polygon.h"
#include "power.h"
#include "presence.h"
#include "quant.h"
#include "setup.h"
#include "shader.h"
#include "spandda.h"
#include "span256.h"
#include "span512.h"
#include "trace.h"

/* Pixels the span DDA hands to the quantiser at a time. */
#define SPAN_CHUNK 256
/* A channel's row of values for a chunk, with room past it for the 32 a short span's ramp
 * stores whatever its length (fit_rows_phong_loop) */
#define CHUNK_ROW (SPAN_CHUNK + 32)

const char *spanfx_unit_name(int unit)
{
    static const char *const names[SPANFX_UNIT_COUNT] = {"input",     "setup",  "recip", "edge_walk", "span_dda",
                                                         "normalise", "shader", "power", "depth", "output",
                                                         "persp"};
    return unit >= 0 && unit < SPANFX_UNIT_COUNT ? names[unit] : NULL;
}

uint64_t spanfx_pipeline_fill(const spanfx_design *d, const spanfx_presence *p)
{
    uint64_t fill = SPANFX_PIPE_LATENCY;
    if (p->phong) {
        spanfx_norm_unit nu;
        spanfx_norm_init(&nu, d);
        fill += (uint64_t)(d->norm_pipelined ? spanfx_norm_latency(&nu) : spanfx_norm_cycles(&nu, 0)) +
                SPANFX_SHADER_DEPTH;
    }
    if (p->specular) {
        spanfx_power_unit pw;
        spanfx_power_init(&pw, d);
        spanfx_power_load(&pw, p->max_shininess);
        fill += (uint64_t)(d->power_pipelined ? spanfx_power_latency(&pw, p->max_shininess)
                                              : spanfx_power_cycles(&pw, 0));
    }
    if (p->depth) fill += SPANFX_DEPTH_DEPTH;
    if (p->persp) {
        /* the divider of the wider accumulators sets the depth of the pixel pipeline */
        spanfx_persp_unit pc, pn;
        spanfx_persp_init(&pc, d, fx_sq(d->dda_int_bits, d->dda_frac_bits));
        spanfx_persp_init(&pn, d, fx_sq(d->normal_dda_int_bits, d->normal_dda_frac_bits));
        const int lc = spanfx_persp_latency(&pc), ln = p->phong ? spanfx_persp_latency(&pn) : 0;
        fill += (uint64_t)(lc > ln ? lc : ln);
    }
    return fill;
}

/* Every code of an array (n rows of `cols` values) within format f; the message names the array,
 * row and column. */
static int check_range(const int64_t *v, int64_t n, int cols, fx_fmt f, const char *what, char *err, size_t errlen)
{
    for (int64_t k = 0; k < n * cols; k++) {
        if (v[k] < fx_min(f) || v[k] > fx_max(f)) {
            snprintf(err, errlen, "stream: %s[%lld][%d] = %lld outside %cQ%d.%d [%lld, %lld]", what,
                     (long long)(k / cols), (int)(k % cols), (long long)v[k], f.is_signed ? 's' : 'u', f.int_bits,
                     f.frac_bits, (long long)fx_min(f), (long long)fx_max(f));
            return -1;
        }
    }
    return 0;
}

static int check_phong(const spanfx_design *d, const spanfx_stream *s, char *err, size_t errlen)
{
    if (s->n_lights < 0 || s->n_lights > SPANFX_MAX_LIGHTS) {
        snprintf(err, errlen, "stream: %lld lights; the shader takes 0 to %d", (long long)s->n_lights,
                 SPANFX_MAX_LIGHTS);
        return -1;
    }
    for (int64_t m = 0; m < s->n_materials; m++) {
        if (s->mat_shininess[m] < 1 || s->mat_shininess[m] > 2048) {
            snprintf(err, errlen, "stream: material %lld has shininess %d; allowed 1 to 2048", (long long)m,
                     (int)s->mat_shininess[m]);
            return -1;
        }
    }
    const fx_fmt col = fx_uq(d->color_int_bits, d->color_frac_bits), unit = fx_sq(1, d->unit_frac_bits);
    const fx_fmt nrm = fx_sq(1, d->normal_frac_bits);
    const int64_t nm = s->n_materials, nl = s->n_lights;
    if (check_range(s->normal_q, s->n_verts, 3, nrm, "normal_q", err, errlen) ||
        check_range(s->mat_ambient_q, nm, 3, col, "mat_ambient_q", err, errlen) ||
        check_range(s->mat_diffuse_q, nm * nl, 3, col, "mat_diffuse_q", err, errlen) ||
        check_range(s->mat_specular_q, nm * nl, 3, col, "mat_specular_q", err, errlen) ||
        check_range(s->light_q, nl, 3, unit, "light_q", err, errlen) ||
        check_range(s->half_q, nl, 3, unit, "half_q", err, errlen))
        return -1;
    int any_interp = 0;
    for (int64_t k = 0; k < nl; k++) any_interp |= s->light_interp[k] != 0;
    if (any_interp && (check_range(s->vlight_q, s->n_verts * nl, 3, nrm, "vlight_q", err, errlen) ||
                       check_range(s->vhalf_q, s->n_verts * nl, 3, nrm, "vhalf_q", err, errlen)))
        return -1;
    return 0;
}

int spanfx_polygon_convex(const int64_t *x, const int64_t *y, int n)
{
    /* the edges of non-zero length, in order: a repeated vertex turns nothing */
    int64_t ex[SPANFX_POLY_MAX_VERTS], ey[SPANFX_POLY_MAX_VERTS];
    int m = 0;
    if (n > SPANFX_POLY_MAX_VERTS) return 0;
    for (int k = 0; k < n; k++) {
        const int64_t dx = x[(k + 1) % n] - x[k], dy = y[(k + 1) % n] - y[k];
        if (dx != 0 || dy != 0) {
            ex[m] = dx;
            ey[m] = dy;
            m++;
        }
    }
    int sign = 0, ychanges = 0;
    int64_t last_dy = 0;
    for (int k = 0; k < m; k++) {
        const int b = (k + 1) % m;
        const int64_t cr = ex[k] * ey[b] - ey[k] * ex[b], dot = ex[k] * ex[b] + ey[k] * ey[b];
        /* a straight line may go on, but not fold back on itself: its two directions would
         * leave no interior between their half-planes */
        if (cr == 0 && dot < 0) return 0;
        const int sg = cr > 0 ? 1 : cr < 0 ? -1 : 0;
        if (sg && sign && sg != sign) return 0;
        if (sg) sign = sg;
        if (ey[k] != 0) {
            if (last_dy != 0 && (ey[k] > 0) != (last_dy > 0)) ychanges++;
            last_dy = ey[k];
        }
    }
    /* close the loop: compare the last direction with the first */
    for (int k = 0; k < m; k++)
        if (ey[k] != 0) {
            if ((ey[k] > 0) != (last_dy > 0)) ychanges++;
            break;
        }
    return ychanges <= 2;
}

int spanfx_stream_check(const spanfx_design *d, const spanfx_stream *s, char *err, size_t errlen)
{
    if (s->n_prims < 0 || s->n_verts < 0) {
        snprintf(err, errlen, "stream: negative primitive or vertex count");
        return -1;
    }
    if (s->prim_offsets[0] != 0 || s->prim_offsets[s->n_prims] != s->n_verts) {
        snprintf(err, errlen, "stream: prim_offsets must start at 0 and end at n_verts = %lld",
                 (long long)s->n_verts);
        return -1;
    }
    int any_phong = 0;
    for (int64_t p = 0; p < s->n_prims; p++) {
        int64_t n = s->prim_offsets[p + 1] - s->prim_offsets[p];
        if (n < 3 || n > SPANFX_POLY_MAX_VERTS) {
            snprintf(err, errlen, "stream: primitive %lld has %lld vertices; allowed 3 to %d (convex polygons)",
                     (long long)p, (long long)n, SPANFX_POLY_MAX_VERTS);
            return -1;
        }
        if (n > 3 && !spanfx_polygon_convex(s->xq + s->prim_offsets[p], s->yq + s->prim_offsets[p], (int)n)) {
            snprintf(err, errlen, "stream: primitive %lld (%lld vertices) is not a convex polygon", (long long)p,
                     (long long)n);
            return -1;
        }
        if (s->prim_shading[p] > SPANFX_SHADE_PHONG) {
            snprintf(err, errlen, "stream: primitive %lld has shading mode %d; allowed 0 (flat), 1 (gouraud), 2 (phong)",
                     (long long)p, (int)s->prim_shading[p]);
            return -1;
        }
        if (s->prim_shading[p] == SPANFX_SHADE_PHONG) {
            any_phong = 1;
            if (s->prim_material[p] < 0 || s->prim_material[p] >= s->n_materials) {
                snprintf(err, errlen, "stream: primitive %lld has material %d; the table has %lld materials",
                         (long long)p, (int)s->prim_material[p], (long long)s->n_materials);
                return -1;
            }
        }
    }
    const fx_fmt pos = fx_sq(spanfx_coord_int_bits(d), d->subpixel_bits), col = fx_uq(d->color_int_bits, d->color_frac_bits);
    if (check_range(s->xq, s->n_verts, 1, pos, "xq", err, errlen) ||
        check_range(s->yq, s->n_verts, 1, pos, "yq", err, errlen) ||
        check_range(s->color_q, s->n_verts, 3, col, "color_q", err, errlen) ||
        check_range(s->flat_q, s->n_prims, 3, col, "flat_q", err, errlen))
        return -1;
    if (any_phong && check_phong(d, s, err, errlen) != 0) return -1;
    if (d->interp == SPANFX_INTERP_PERSPECTIVE) {
        if (!s->invw_q && s->n_verts > 0) {
            snprintf(err, errlen, "stream: no vertex 1/w (invw_q) for interp = perspective");
            return -1;
        }
        const fx_fmt qf = fx_uq(1, d->persp_frac_bits);
        for (int64_t v = 0; v < s->n_verts; v++)
            if (s->invw_q[v] < 1 || s->invw_q[v] > (INT64_C(1) << d->persp_frac_bits)) {
                snprintf(err, errlen, "stream: invw_q[%lld] = %lld outside [1, %lld]: 1/w as uQ%d.%d, normalised to 1 at "
                         "its primitive's nearest vertex", (long long)v, (long long)s->invw_q[v],
                         (long long)(INT64_C(1) << d->persp_frac_bits), qf.int_bits, qf.frac_bits);
                return -1;
            }
    }
    return 0;
}

int spanfx_stream_check_depth(const spanfx_design *d, const spanfx_stream *s, const spanfx_presence *p, char *err,
                              size_t errlen)
{
    if (!p->depth) return 0;
    if (spanfx_depth_bits(d) > d->dda_frac_bits || spanfx_depth_bits(d) > d->normal_dda_frac_bits) {
        snprintf(err, errlen, "design field depth_bits = %d must be <= dda_frac_bits = %d and normal_dda_frac_bits = %d "
                 "(z rides in the attribute accumulators), and the depth unit is present (depth_test = auto and "
                 "primitives overlap)", spanfx_depth_bits(d), (int)d->dda_frac_bits, (int)d->normal_dda_frac_bits);
        return -1;
    }
    if (!s->zq && s->n_verts > 0) {
        snprintf(err, errlen, "stream: no window depth (zq) for the depth unit");
        return -1;
    }
    return check_range(s->zq, s->n_verts, 1, fx_uq(0, spanfx_depth_bits(d)), "zq", err, errlen);
}

typedef struct phong_ctx {
    spanfx_norm_unit norm;
    spanfx_shader_unit shader;
    spanfx_quant_unit q;
    spanfx_power_unit *power;          /* one per material, loaded with its shininess */
    const spanfx_material_regs *mat;   /* current primitive's material */
    const spanfx_power_unit *pw;       /* its power unit */
    int ii;                            /* cycles per pixel of the slowest per-pixel unit */
    int ii_norm, ii_power;
    int ii_vectors;                    /* normaliser cycles per pixel for all its vectors */
    int n_interp;                      /* lights whose L and H are interpolated */
    int interp[SPANFX_MAX_LIGHTS];     /* per light: 1 if interpolated */
    int nch;                           /* interpolated channels: 3 + 6 n_interp */
    int64_t material;                  /* current primitive's material index */
} phong_ctx;

typedef struct raster_ctx {
    const spanfx_design *d;
    const spanfx_setup_unit *su;       /* the setup of the current primitive's attribute set */
    spanfx_quant_unit q;
    fx_fmt reg;
    /* The colour codes and ids of rows row0 onwards (rgb_at, id_at): the band's rows in the
     * thread's own buffers, copied to the frame when the band is done (engine_thread_run), or the
     * frame itself (row0 0) */
    uint16_t *rgb;
    int32_t *prim_id;
    int64_t row0;
    spanfx_counters *c;
    phong_ctx *ph;                     /* non-null while a Phong primitive is drawn */
    spanfx_trace *tr;                  /* non-null when unit-boundary records are wanted */
    int64_t prim;                      /* primitive being drawn, for the records */
    int64_t row;                       /* scanline being drawn */
    int64_t x0;                        /* first pixel of the current chunk */
    int64_t *norm_in, *norm_out;       /* reserved normaliser records of the current chunk */
    const spanfx_depth_unit *depth;    /* the depth unit, or NULL without one */
    int zch;                           /* depth channel of the current primitive, or -1 */
    /* the perspective divider of the current primitive's attribute set, or NULL (affine, flat):
     * channels [0, na) carry a q, channel na carries q (persp.h) */
    const spanfx_persp_unit *pu;
    int na;
    int ncol;                          /* colour channels of the chip: 3, or 1 when grey */
    int one_pass;                      /* the primitive's spans may take the one-pass depth kernel */
    const struct fit_limits *lim;      /* rows_fit's limits for the primitive's accumulators */
    struct fit_limits *lim_color, *lim_normal;
    int fit;                           /* rows_fit of the left edge's values, -1 when 0; 0 unknown */
    int phong_rows;                    /* a Phong primitive's rows may fill the block in one loop */
    int span_kernel;                   /* the fit row loop's spans eight at a time: 2 span512.h, 1
                                        * span256.h; 0 the scalar loop */
    /* The band of rows being drawn, [y0, y1) (engine_thread_run). Work on other bands' rows (a
     * primitive's setup, the edge walk down to the band) is done again here but counted into
     * `scratch`, so that every event, busy cycle and pixel is counted once, in its band. */
    int64_t y0, y1;
    spanfx_counters *own, *scratch;
    struct frag_block *blk;            /* Phong fragments waiting for the per-pixel units, or NULL */
} raster_ctx;

typedef struct fit_limits {
    double lo[4], hi[4];
} fit_limits;

/* The fragments of Phong spans gathered into one block for the normaliser, shader and quantiser:
 * a short span keeps the units' loops at a few pixels, and their fixed cost per call would be
 * paid per span, or per primitive for a mesh's small triangles. The units are per-pixel
 * functions, so the codes are those of a span at a time; the block is drawn (depth test and
 * writes in fragment order, that is stream order, each run with its primitive's id) when full,
 * before a primitive that is not Phong or is of another material (whose material registers the
 * units would read), at the end of the band, and at the end of each primitive when the caller
 * asks for each primitive's events (read after its fragments are drawn). Traced frames draw span
 * by span, so that the records keep their order. */
typedef struct frag_block {
    int64_t n;
    int nseg;
    spanfx_depth_seg seg[SPAN_CHUNK];
    int64_t vals[SPANFX_MAX_CHANNELS][CHUNK_ROW];
} frag_block;

/* Rows of a band: the frame is drawn a band at a time, each band's primitives in stream order,
 * so that the band's colours, ids and z stay in cache while its primitives are drawn; the threads
 * take bands in turn. A band is the power of two of rows, 8 to 64, that keeps it within
 * SPANFX_BAND_PIXELS (3.4 MB of colour, id and z; 64 rows up to 4096 pixels, 32 at 7680). A
 * primitive reaching several bands is set up in each, so taller bands set up less: at 3840 and
 * 7680 pixels, where a band is larger than a core's L2 either way, 64 and 32 rows drew the bunny
 * 1.06x and 1.16x as fast as the half of that (Zen 4, L2 1 MB, L3 32 MB; the same frames). The
 * frame is the same for any band (tests/test_threads.py). A traced frame is one band.
 *
 * A frame with Phong primitives takes a quarter of that (SPANFX_BAND_PIXELS_PHONG: 32 rows at
 * 1920, about 0.9 MB), which keeps a band within L2: a Phong pixel costs several times a Gouraud
 * one, so the set-up the thinner bands repeat weighs less than the depth unit's misses on a band
 * out of L2. bench/ab.py teapot_phong at 1920x1080 drew 1.02x to 1.10x as fast as with 64 rows
 * in six runs, one thread and two; the teapot's Gouraud frame 0.95x, so it keeps the taller band. */
#ifndef SPANFX_BAND_PIXELS
#define SPANFX_BAND_PIXELS (INT64_C(1) << 18)
#endif
#ifndef SPANFX_BAND_PIXELS_PHONG
#define SPANFX_BAND_PIXELS_PHONG (INT64_C(1) << 16)
#endif

static int64_t band_rows(const spanfx_design *d, int any_phong)
{
    const int64_t budget = any_phong ? SPANFX_BAND_PIXELS_PHONG : SPANFX_BAND_PIXELS;
    int64_t rows = 64;
    while (rows > 8 && rows * d->width > budget) rows /= 2;
    return rows;
}

static inline uint16_t *rgb_at(const raster_ctx *x, int64_t j, int64_t i)
{
    return x->rgb + ((j - x->row0) * x->d->width + i) * 3;
}

static inline int32_t *id_at(const raster_ctx *x, int64_t j, int64_t i)
{
    return x->prim_id + (j - x->row0) * x->d->width + i;
}

static inline int row_owned(const raster_ctx *x, int64_t j)
{
    return j >= x->y0 && j < x->y1;
}

static void trace_setup_in(spanfx_trace *tr, const spanfx_stream *s, int64_t p, const int64_t *attr, int nch,
                           int ncol, int persp);

/* Channels used by the span: the interpolated ones, or the constant colours of a flat
 * primitive. */
static int span_channels(const raster_ctx *x, const spanfx_setup_out *o)
{
    return o->nch > 0 ? o->nch : x->ncol;
}

/* A grey chip drives its one colour code onto all three framebuffer channels. */
static void grey_to_rgb(uint16_t *rgb, int64_t n)
{
    for (int64_t k = 0; k < n; k++) rgb[k * 3 + 1] = rgb[k * 3 + 2] = rgb[k * 3];
}

/* Phong pixels of a chunk: normal (channels 0-2) and interpolated light vectors (3 + 6 i ..)
 * -> normaliser -> shader -> quantiser. */
static void phong_chunk(raster_ctx *x, int64_t (*vals)[CHUNK_ROW], int64_t m, uint16_t *row)
{
    phong_ctx *ph = x->ph;
    int32_t unit[SPANFX_MAX_CHANNELS][SPAN_CHUNK];
    int64_t col[3][SPAN_CHUNK];
    int64_t *const c3[3] = {col[0], col[1], col[2]};
    const int nvec = ph->nch / 3;
    for (int v = 0; v < ph->nch; v += 3) {
        const int64_t *const in3[3] = {vals[v], vals[v + 1], vals[v + 2]};
        int32_t *const out3[3] = {unit[v], unit[v + 1], unit[v + 2]};
        spanfx_norm_run(&ph->norm, in3, m, out3, x->c);
        if (x->tr) {
            /* pixel-major, vectors in order within a pixel */
            int64_t *ri = spanfx_trace_reserve(x->tr, SPANFX_TR_NORM_IN, v == 0 ? (size_t)(m * nvec) : 0);
            int64_t *ro = spanfx_trace_reserve(x->tr, SPANFX_TR_NORM_OUT, v == 0 ? (size_t)(m * nvec) : 0);
            if (v == 0) {
                x->norm_in = ri;
                x->norm_out = ro;
            }
            if (x->norm_in && x->norm_out)
                for (int64_t p = 0; p < m; p++) {
                    int64_t *a = x->norm_in + (p * nvec + v / 3) * 7, *b = x->norm_out + (p * nvec + v / 3) * 8;
                    a[0] = b[0] = x->prim;
                    a[1] = b[1] = x->row;
                    a[2] = b[2] = x->x0 + p;
                    a[3] = b[3] = v / 3;
                    int zero = 1;
                    for (int i = 0; i < 3; i++) {
                        a[4 + i] = in3[i][p];
                        b[4 + i] = out3[i][p];
                        zero &= out3[i][p] == 0;
                    }
                    b[7] = zero;
                }
        }
    }
    spanfx_light_vectors lv;
    int base = 3;
    for (int k = 0; k < SPANFX_MAX_LIGHTS; k++) {
        for (int i = 0; i < 3; i++) {
            lv.lv[k][i] = ph->interp[k] ? unit[base + i] : NULL;
            lv.hv[k][i] = ph->interp[k] ? unit[base + 3 + i] : NULL;
        }
        if (ph->interp[k]) base += 6;
    }
    const int32_t *const n3[3] = {unit[0], unit[1], unit[2]};
    if (!x->tr) {
        /* the shader's colours straight to codes: no record wants them */
        spanfx_shade_codes(&ph->shader, ph->pw, ph->mat, n3, ph->n_interp ? &lv : NULL, m, &ph->q, row, x->c);
        return;
    }
    spanfx_shader_run(&ph->shader, ph->pw, ph->mat, n3, ph->n_interp ? &lv : NULL, m, c3, x->c);
    const int64_t *const cq[3] = {col[0], col[1], col[2]};
    spanfx_quant_rgb(&ph->q, cq, x->ncol, m, row, &x->c->sat[SPANFX_UNIT_OUTPUT]);
    const int g = x->ncol > 1, b2 = 2 * g; /* a grey shader's one colour, as the output bus carries it */
    for (int64_t p = 0; p < m; p++) {
        int64_t a[7] = {x->prim, x->row, x->x0 + p, ph->material, unit[0][p], unit[1][p], unit[2][p]};
        int64_t b[6] = {x->prim, x->row, x->x0 + p, col[0][p], col[g][p], col[b2][p]};
        spanfx_trace_emit(x->tr, SPANFX_TR_SHADE_IN, a);
        spanfx_trace_emit(x->tr, SPANFX_TR_SHADE_OUT, b);
    }
}

/* The depth unit's test of m fragments of row j from column i0 (depth.h), then the writes of
 * those that pass: colour codes, primitive, and their records. Returns the number written. */
static uint64_t depth_test(raster_ctx *x, const int64_t *z, int64_t m, int64_t j, int64_t i0, const uint16_t *codes,
                           int32_t prim)
{
    if (!x->tr)
        return (uint64_t)spanfx_depth_write(x->depth, z, x->reg.frac_bits, m, j, i0, codes, prim,
                                            rgb_at(x, j, i0), id_at(x, j, i0),
                                            &x->c->sat[SPANFX_UNIT_DEPTH]);
    int64_t zc[SPAN_CHUNK], old[SPAN_CHUNK];
    uint8_t pass[SPAN_CHUNK];
    const int64_t written = spanfx_depth_run(x->depth, z, x->reg.frac_bits, m, j, i0, zc, old, pass,
                                             &x->c->sat[SPANFX_UNIT_DEPTH]);
    uint16_t *out = rgb_at(x, j, i0);
    int32_t *ids = id_at(x, j, i0);
    for (int64_t k = 0; k < m; k++) {
        if (!pass[k]) continue;
        ids[k] = prim;
        for (int ch = 0; ch < 3; ch++) out[k * 3 + ch] = codes[k * 3 + ch];
    }
    if (x->tr)
        for (int64_t k = 0; k < m; k++) {
            int64_t r[6] = {x->prim, j, i0 + k, zc[k], old[k], pass[k]};
            spanfx_trace_emit(x->tr, SPANFX_TR_DEPTH, r);
            if (!pass[k]) continue;
            int64_t q[6] = {x->prim, j, i0 + k, codes[k * 3], codes[k * 3 + 1], codes[k * 3 + 2]};
            spanfx_trace_emit(x->tr, SPANFX_TR_PIXEL, q);
        }
    return (uint64_t)written;
}

/* Draws the gathered fragments (frag_block). */
static void flush_block(raster_ctx *x)
{
    frag_block *b = x->blk;
    if (!b || b->n == 0) return;
    spanfx_counters *c = x->own;
    x->c = c;
    uint16_t codes[SPAN_CHUNK * 3];
    const int64_t W = x->d->width;
    phong_chunk(x, b->vals, b->n, codes);
    if (x->depth) {
        const uint64_t written = (uint64_t)spanfx_depth_write_segs(x->depth, b->vals[x->zch], x->reg.frac_bits, b->seg,
                                                                   b->nseg, codes, rgb_at(x, x->depth->row0, 0),
                                                                   id_at(x, x->depth->row0, 0), W,
                                                                   &c->sat[SPANFX_UNIT_DEPTH]);
        SPANFX_COUNT(c->pixels_shaded, written);
        SPANFX_COUNT(c->depth_failed, (uint64_t)b->n - written);
    } else {
        int64_t off = 0;
        for (int k = 0; k < b->nseg; k++) {
            const int64_t j = b->seg[k].j, i0 = b->seg[k].i0, m = b->seg[k].m;
            memcpy(rgb_at(x, j, i0), codes + off * 3, (size_t)(m * 3) * sizeof *codes);
            off += m;
        }
        SPANFX_COUNT(c->pixels_shaded, (uint64_t)b->n);
    }
    b->n = 0;
    b->nseg = 0;
}

/* A Gouraud or flat span with a depth unit, untraced, whose adders neither wrap nor clamp at
 * the quantiser (a mesh's usual span): the z adder, the quantiser's closed form, the depth test
 * and the writes in one pass over the span, rounding mode and compare function constant. The
 * same z codes, colour codes, writes and counts as the chunked path (spanfx_span_run,
 * spanfx_quant_span, spanfx_depth_write): with no wrap the adder's values are c + k g exactly,
 * and the codes are the closed form's (tests/test_threads.py, tests/test_vectors_path.py
 * compare the frames with the traced path's). Returns the fragments written. */
FX_ALWAYS_INLINE uint64_t gouraud_depth_loop(raster_ctx *x, fx_round rnd, int func, const int64_t *start,
                                             const int64_t *gx, int64_t n, int64_t j, int64_t a, int32_t prim)
{
    const spanfx_depth_unit *u = x->depth;
    const int64_t max = x->q.max_code;
    const int f = x->q.frac_bits, nc = x->ncol, zch = x->zch;
    uint64_t t[3] = {0, 0, 0}, G[3] = {0, 0, 0};
    for (int ch = 0; ch < nc; ch++) {
        t[ch] = (uint64_t)start[ch] * (uint64_t)max;
        G[ch] = (uint64_t)gx[ch] * (uint64_t)max;
    }
    int32_t *zb = u->zbuf + (j - u->row0) * u->width + a;
    uint16_t *rgb = rgb_at(x, j, a);
    int32_t *ids = id_at(x, j, a);
    const fx_fmt zf = fx_uq(0, u->bits);
    const int shift = x->reg.frac_bits - u->bits;
    const int64_t z0 = start[zch], gz = gx[zch];
    int64_t zv = z0;
    uint64_t passed = 0;
    for (int64_t k = 0; k < n; k++, zv += gz) {
        const int64_t c = fx_narrow(zv, shift, zf, FX_HALF_EVEN, FX_SAT, NULL), o = zb[k];
        const int p = spanfx_depth_pass(func, c, o);
        if (p) {
            zb[k] = (int32_t)c;
            ids[k] = prim;
            const uint16_t r = spanfx_quant_code(t[0], f, rnd);
            rgb[3 * k] = r;
            rgb[3 * k + 1] = nc > 1 ? spanfx_quant_code(t[1], f, rnd) : r;
            rgb[3 * k + 2] = nc > 1 ? spanfx_quant_code(t[2], f, rnd) : r;
        }
        for (int ch = 0; ch < 3; ch++) t[ch] += G[ch];
        passed += (uint64_t)p;
    }
    /* z is linear along the span and its narrowing monotone, so the codes' extremes are those of
     * the ends; a run reaching a clamp's code is counted value by value */
    const int64_t c0 = fx_narrow(z0, shift, zf, FX_HALF_EVEN, FX_SAT, NULL);
    const int64_t c1 = n > 0 ? fx_narrow(z0 + (n - 1) * gz, shift, zf, FX_HALF_EVEN, FX_SAT, NULL) : c0;
    const int64_t cmin = c0 < c1 ? c0 : c1, cmax = c0 < c1 ? c1 : c0;
    if (n > 0 && (cmin == 0 || cmax == fx_max(zf))) {
        uint64_t events = 0;
        zv = z0;
        for (int64_t k = 0; k < n; k++, zv += gz) (void)fx_narrow(zv, shift, zf, FX_HALF_EVEN, FX_SAT, &events);
        SPANFX_COUNT(x->c->sat[SPANFX_UNIT_DEPTH], events);
    }
    return passed;
}

/* An RGB Gouraud span without a depth unit that neither wraps nor clamps: the three channels'
 * closed-form codes (spanfx_quant_code, as spanfx_quant_span gives them) written a pixel at a
 * time, in one pass over the row. */
FX_ALWAYS_INLINE void gouraud_loop(const raster_ctx *x, fx_round rnd, const int64_t *start, const int64_t *gx,
                                   int64_t n, uint16_t *row)
{
    const int64_t max = x->q.max_code;
    const int f = x->q.frac_bits;
    uint64_t t0 = (uint64_t)start[0] * (uint64_t)max, t1 = (uint64_t)start[1] * (uint64_t)max,
             t2 = (uint64_t)start[2] * (uint64_t)max;
    const uint64_t g0 = (uint64_t)gx[0] * (uint64_t)max, g1 = (uint64_t)gx[1] * (uint64_t)max,
                   g2 = (uint64_t)gx[2] * (uint64_t)max;
    for (int64_t k = 0; k < n; k++, t0 += g0, t1 += g1, t2 += g2) {
        row[3 * k] = spanfx_quant_code(t0, f, rnd);
        row[3 * k + 1] = spanfx_quant_code(t1, f, rnd);
        row[3 * k + 2] = spanfx_quant_code(t2, f, rnd);
    }
}

SPANFX_VECTORISED static void gouraud_span(const raster_ctx *x, const int64_t *start, const int64_t *gx, int64_t n,
                                           uint16_t *row)
{
    switch (x->q.rnd) {
    case FX_TRUNC: gouraud_loop(x, FX_TRUNC, start, gx, n, row); break;
    case FX_HALF_UP: gouraud_loop(x, FX_HALF_UP, start, gx, n, row); break;
    default: gouraud_loop(x, FX_HALF_EVEN, start, gx, n, row); break;
    }
}

SPANFX_VECTORISED static uint64_t gouraud_depth_span(raster_ctx *x, const int64_t *start, const int64_t *gx,
                                                     int64_t n, int64_t j, int64_t a, int32_t prim)
{
#define GD_FUNCS(R)                                                                  \
    switch (x->depth->func) {                                                        \
    case 0: return gouraud_depth_loop(x, R, 0, start, gx, n, j, a, prim);            \
    case 1: return gouraud_depth_loop(x, R, 1, start, gx, n, j, a, prim);            \
    case 2: return gouraud_depth_loop(x, R, 2, start, gx, n, j, a, prim);            \
    case 3: return gouraud_depth_loop(x, R, 3, start, gx, n, j, a, prim);            \
    default: return gouraud_depth_loop(x, R, 4, start, gx, n, j, a, prim);           \
    }
    switch (x->q.rnd) {
    case FX_TRUNC: GD_FUNCS(FX_TRUNC)
    case FX_HALF_UP: GD_FUNCS(FX_HALF_UP)
    default: GD_FUNCS(FX_HALF_EVEN)
    }
#undef GD_FUNCS
}

/* Whether every pixel a triangle's rows may draw from registers cl at pixel (i, j) onwards goes
 * through the row loops below without a check of its own: 2 when no adder wraps, no colour code
 * clamps (Gouraud and flat), and no z falls outside the depth unit's codes (where its narrowing
 * would saturate); 1 when colours may clamp (the clamping row loop counts them); 0
 * otherwise. The
 * adders' values at pixel (i', j') are cl + gx (i' - i) + gy (j' - j), exactly, wherever they
 * stay within the register (segment's steps, and a span's start); that is a linear function,
 * and a drawn pixel's centre lies in the triangle, so its extremes over the drawn pixels lie
 * within those at the three vertices. They are evaluated in double, with a margin far above
 * its rounding; a triangle within the margin of a limit takes the per-span checks instead. */
static int rows_fit(const raster_ctx *x, const spanfx_setup_out *o, const int64_t *cl, int64_t i, int64_t j)
{
    const spanfx_edge *e0 = &o->edge[0], *e2 = &o->edge[2];
    /* 1 / 2^(sp + 1), exact: the products by it are the quotients, without six divisions */
    const double inv_u = 1.0 / (double)(INT64_C(2) << x->d->subpixel_bits);
    /* the vertices (doubled units) in pixel coordinates relative to (i, j): centre (i, j) is 0 */
    const double vx[3] = {(double)e0->xa * inv_u - 0.5 - (double)i, (double)e2->xa * inv_u - 0.5 - (double)i,
                          (double)(e0->xa + e0->dx) * inv_u - 0.5 - (double)i};
    const double vy[3] = {(double)e0->ya * inv_u - 0.5 - (double)j, (double)e2->ya * inv_u - 0.5 - (double)j,
                          (double)e0->yb * inv_u - 0.5 - (double)j};
    /* the largest offsets, for a bound on the terms' magnitudes shared by the channels */
    double ax = 0, ay = 0;
    for (int k = 0; k < 3; k++) {
        ax = fabs(vx[k]) > ax ? fabs(vx[k]) : ax;
        ay = fabs(vy[k]) > ay ? fabs(vy[k]) : ay;
    }
    const fit_limits *lim = x->lim;
    int level = x->q.rnd == FX_HALF_EVEN ? 0 : 2; /* the row loop has the output's two roundings */
    for (int ch = 0; level && ch < o->nch; ch++) {
        const int kind = ch == x->zch ? 2 : ch < x->ncol && !x->ph ? 1 : 0;
        const double c = (double)cl[ch], gx = (double)o->gx[ch], gy = (double)o->gy[ch];
        double vmin = c, vmax = c;
        for (int k = 0; k < 3; k++) {
            const double v = c + gx * vx[k] + gy * vy[k];
            vmin = v < vmin ? v : vmin;
            vmax = v > vmax ? v : vmax;
        }
        /* at least each vertex's |c| + |gx vx| + |gy vy|, which bounds the sums' rounding */
        const double mag = fabs(c) + fabs(gx) * ax + fabs(gy) * ay;
        const double margin = mag * 0x1p-40 + 4.0;
        if (vmin - margin >= lim->lo[kind] && vmax + margin < lim->hi[kind]) continue;
        /* a colour beyond the quantiser's range clamps there, counted, if its t = v (2^out - 1)
         * stays exact in 64 bits (the clamping row loop) */
        level = kind == 1 && vmin - margin >= lim->lo[3] && vmax + margin < lim->hi[3] ? 1 : 0;
    }
    return level;
}

/* rows_fit's limits of an accumulator format: kind 0 the register's range (any channel), 1 also
 * the output quantiser's (a Gouraud or flat colour: t = v (2^out - 1) within [-half,
 * (max + 1) 2^f - half)), 2 z codes 0 to zmax (round half even of v / 2^zshift), 3 a colour
 * the clamping row loop takes (|t| < 2^62 within the register). */
static void fit_limits_init(fit_limits *lim, const raster_ctx *x, fx_fmt reg)
{
    const double max = (double)x->q.max_code, half = x->q.rnd == FX_TRUNC ? 0.0 : (double)(INT64_C(1) << (x->q.frac_bits - 1));
    const double tq = (double)(INT64_C(1) << x->q.frac_bits);
    const int zbits = x->depth ? x->depth->bits : 1, zshift = reg.frac_bits - zbits;
    const double zs = (double)(INT64_C(1) << (zshift > 0 ? zshift : 0)), zmax = (double)((INT64_C(1) << zbits) - 1);
    const double lo = (double)fx_min(reg), hi = (double)fx_max(reg);
    lim->lo[0] = lo;
    lim->hi[0] = hi;
    lim->lo[1] = lo > -half / max ? lo : -half / max;
    lim->hi[1] = hi < ((max + 1) * tq - half) / max ? hi : ((max + 1) * tq - half) / max;
    lim->lo[2] = lo > -zs / 2 ? lo : -zs / 2;
    lim->hi[2] = hi < (zmax + 0.5) * zs ? hi : (zmax + 0.5) * zs;
    lim->lo[3] = lo > -0x1p62 / max ? lo : -0x1p62 / max;
    lim->hi[3] = hi < 0x1p62 / max ? hi : 0x1p62 / max;
}

#ifndef SPANFX_SPAN256_MIN
#define SPANFX_SPAN256_MIN 16 /* the AVX2 kernel's shortest span (fit_rows_loop) */
#endif

/* rows [j, end) of a segment that rows_fit admits, for rounding rnd, compare func and nc colour
 * channels (3, or 1 on a grey chip; z is channel nc): the edge walk, each span's start and the
 * one-pass kernel without a check per span, the counts summed for the rows, the registers of
 * both walkers and of the left edge's values held in locals. The same codes, writes and counts
 * as span() row by row (a span the proof covers takes its one-pass path there, without a wrap,
 * clamp or depth saturation). Returns the rows' raster cycles. */
FX_ALWAYS_INLINE uint64_t fit_rows_loop(raster_ctx *x, fx_round rnd, int func, int nc, int clamp, int vk,
                                        const spanfx_setup_out *o,
                                        spanfx_walk_edge *lw, spanfx_walk_edge *rw, int64_t *cl, const int64_t *step_a,
                                        const int64_t *step_b, int64_t j, int64_t end, int32_t prim, uint64_t walk)
{
    const spanfx_depth_unit *u = x->depth;
    const int64_t W = x->d->width, max = x->q.max_code;
    const int f = x->q.frac_bits, ppc = x->d->pixels_per_clock;
    const int shift = x->reg.frac_bits - u->bits;
    const fx_fmt reg = x->reg;
    /* channel k of the kernel: colour k (the one colour thrice on a grey chip), then z */
    int64_t c[4], step[2][4], gx[4];
    for (int k = 0; k < 4; k++) {
        const int ch = k == 3 ? nc : k < nc ? k : 0;
        c[k] = cl[ch];
        step[0][k] = step_a[ch];
        step[1][k] = step_b[ch];
        gx[k] = o->gx[ch];
    }
    const uint64_t G0 = (uint64_t)gx[0] * (uint64_t)max, G1 = (uint64_t)gx[1] * (uint64_t)max,
                   G2 = (uint64_t)gx[2] * (uint64_t)max;
    const int64_t gz = gx[3];
    const uint64_t bias = rnd == FX_HALF_UP ? UINT64_C(1) << (f - 1) : 0;
#if SPANFX_SPAN512
    span512_steps steps;
    if (vk) {
        const uint64_t g[3] = {G0, G1, G2};
        spanfx_span512_steps(&steps, gz, g);
    }
#endif
    int64_t li = lw->i, lr = lw->r, ri = rw->i, rr = rw->r;
    const int64_t lqs = lw->e->qs, lrs = lw->e->rs, lden = lw->e->den, rqs = rw->e->qs, rrs = rw->e->rs,
                  rden = rw->e->den;
    int32_t *zrow = u->zbuf + (j - u->row0) * u->width, *idrow = id_at(x, j, 0);
    uint16_t *rgbrow = rgb_at(x, j, 0);
    uint64_t cyc = 0, lanes = 0, spans = 0, frags = 0, passed = 0, clamped = 0;
    const uint64_t rows = (uint64_t)(end - j);
    for (; j < end; j++, zrow += u->width, idrow += W, rgbrow += W * 3) {
        const int64_t a = li < 0 ? 0 : li, b = ri > W ? W : ri;
        uint64_t sc = 0;
        if (a < b) {
            const int64_t n = b - a;
            int64_t s0 = c[0], s1 = c[1], s2 = c[2], zv = c[3];
            if (a != li) {
                s0 = fx_add_wrap(s0, fx_mul_wrap(gx[0], a - li, reg), reg);
                s1 = fx_add_wrap(s1, fx_mul_wrap(gx[1], a - li, reg), reg);
                s2 = fx_add_wrap(s2, fx_mul_wrap(gx[2], a - li, reg), reg);
                zv = fx_add_wrap(zv, fx_mul_wrap(gz, a - li, reg), reg);
            }
            /* half up is a shift of t + half: the half rides in t (spanfx_quant_code) */
            uint64_t t0 = (uint64_t)s0 * (uint64_t)max + bias, t1 = (uint64_t)s1 * (uint64_t)max + bias,
                     t2 = (uint64_t)s2 * (uint64_t)max + bias;
            int32_t *zb = zrow + a, *ids = idrow + a;
            uint16_t *rgb = rgbrow + a * 3;
            /* with AVX2 a short span is as cheap one fragment at a time as in groups of eight
             * (bunny at 3840x2160, five pixels a span: no faster; teapot at 1920x1080, 13 a span:
             * 6 % faster on a Zen 3 processor), and the AVX-512 kernel's masked stores take any */
            const int grouped = vk == 2 || (vk == 1 && n >= SPANFX_SPAN256_MIN);
#if SPANFX_SPAN512
            if (grouped) {
                const uint64_t t[3] = {t0, t1, t2};
                passed += vk == 2 ? spanfx_span512(func, clamp, nc, n, zv, &steps, shift, t, f, max, zb, ids, prim, rgb, &clamped)
                                  : spanfx_span256(func, clamp, nc, n, W - a, zv, &steps, shift, t, f, max, zb, ids, prim, rgb,
                                                   &clamped);
            }
#endif
            for (int64_t k = 0; !grouped && !clamp && k < n; k++, zv += gz, t0 += G0, t1 += G1, t2 += G2) {
                const int64_t zc = fx_shr(zv, shift, FX_HALF_EVEN);
                if (spanfx_depth_pass(func, zc, zb[k])) {
                    zb[k] = (int32_t)zc;
                    ids[k] = prim;
                    rgb[3 * k] = (uint16_t)(t0 >> f);
                    rgb[3 * k + 1] = (uint16_t)(t1 >> f);
                    rgb[3 * k + 2] = (uint16_t)(t2 >> f);
                    passed++;
                }
            }
            /* t exact in 64 bits (rows_fit): the code floor(t / 2^f), clamped to [0, max], and
             * each clamped value of a colour channel counted, every fragment's, as the
             * quantiser counts ahead of the depth test */
            for (int64_t k = 0; !grouped && clamp && k < n; k++, zv += gz, t0 += G0, t1 += G1, t2 += G2) {
                const int64_t r0 = fx_floor_shr(fx_u2s(t0), f), r1 = fx_floor_shr(fx_u2s(t1), f),
                              r2 = fx_floor_shr(fx_u2s(t2), f);
                clamped += (uint64_t)((r0 < 0) | (r0 > max));
                if (nc > 1) clamped += (uint64_t)((r1 < 0) | (r1 > max)) + (uint64_t)((r2 < 0) | (r2 > max));
                const int64_t zc = fx_shr(zv, shift, FX_HALF_EVEN);
                if (spanfx_depth_pass(func, zc, zb[k])) {
                    zb[k] = (int32_t)zc;
                    ids[k] = prim;
                    rgb[3 * k] = (uint16_t)(r0 < 0 ? 0 : r0 > max ? max : r0);
                    rgb[3 * k + 1] = (uint16_t)(r1 < 0 ? 0 : r1 > max ? max : r1);
                    rgb[3 * k + 2] = (uint16_t)(r2 < 0 ? 0 : r2 > max ? max : r2);
                    passed++;
                }
            }
            sc = spanfx_cycles_span(n, ppc);
            lanes += sc;
            spans++;
            frags += (uint64_t)n;
        }
        cyc += sc > walk ? sc : walk;
        /* both walkers a row on, and the left edge's values with the left walker's carry: the
         * step chosen by index, not by a branch */
        const int carry = spanfx_walk_step_regs(&li, &lr, lqs, lrs, lden);
        spanfx_walk_step_regs(&ri, &rr, rqs, rrs, rden);
        for (int k = 0; k < 4; k++) c[k] = fx_add_wrap(c[k], step[carry][k], reg);
    }
    lw->i = li;
    lw->r = lr;
    rw->i = ri;
    rw->r = rr;
    for (int k = 0; k < 4; k++) cl[k == 3 ? nc : k < nc ? k : 0] = c[k];
    spanfx_counters *cn = x->c;
    SPANFX_COUNT(cn->busy[SPANFX_UNIT_SPAN_DDA], lanes);
    SPANFX_COUNT(cn->busy[SPANFX_UNIT_OUTPUT], lanes);
    SPANFX_COUNT(cn->sat[SPANFX_UNIT_OUTPUT], clamped);
    SPANFX_COUNT(cn->busy[SPANFX_UNIT_DEPTH], lanes);
    SPANFX_COUNT(cn->depth_failed, frags - passed);
    SPANFX_COUNT(cn->spans, spans);
    SPANFX_COUNT(cn->pixels_shaded, passed);
    SPANFX_COUNT(cn->busy[SPANFX_UNIT_EDGE_WALK], walk * rows);
    SPANFX_COUNT(cn->scanlines, rows);
    return cyc;
}

int spanfx_engine_span_kernel(void)
{
#if SPANFX_SPAN512
    return spanfx_span512_usable() ? 2 : spanfx_span256_usable() ? 1 : 0;
#else
    return 0;
#endif
}

#define FR_ARGS o, lw, rw, cl, step_a, step_b, j, end, prim, walk
/* fit_rows_loop for the primitive's channel count, clamping, compare and rounding (rows_fit
 * admits truncation and half up alone), with span kernel V */
#define FR_LOOP(R, F, V)                                                                                          \
    return x->ncol == 1 ? (clamp ? fit_rows_loop(x, R, F, 1, 1, V, FR_ARGS) : fit_rows_loop(x, R, F, 1, 0, V, FR_ARGS)) \
                        : (clamp ? fit_rows_loop(x, R, F, 3, 1, V, FR_ARGS) : fit_rows_loop(x, R, F, 3, 0, V, FR_ARGS));
#define FR_FUNCS(R, V)                \
    switch (x->depth->func) {         \
    case 0: FR_LOOP(R, 0, V)          \
    case 1: FR_LOOP(R, 1, V)          \
    case 2: FR_LOOP(R, 2, V)          \
    case 3: FR_LOOP(R, 3, V)          \
    default: FR_LOOP(R, 4, V)         \
    }
#define FR_DISPATCH(V)                                      \
    const int clamp = x->fit == 1;                          \
    if (x->q.rnd == FX_TRUNC) FR_FUNCS(FX_TRUNC, V)         \
    FR_FUNCS(FX_HALF_UP, V)
#if SPANFX_SPAN512
/* fit_rows on a processor with AVX-512 (V 2, span512.h) or AVX2 (V 1, span256.h): the spans
 * eight fragments at a time */
#define FR_SIMD(NAME, TARGET, V)                                                                                  \
    TARGET static uint64_t NAME(raster_ctx *x, const spanfx_setup_out *o, spanfx_walk_edge *lw, spanfx_walk_edge *rw, \
                                int64_t *cl, const int64_t *step_a, const int64_t *step_b, int64_t j, int64_t end,  \
                                int32_t prim, uint64_t walk)                                                       \
    {                                                                                                             \
        FR_DISPATCH(V)                                                                                            \
    }
FR_SIMD(fit_rows512, SPAN512_TARGET, 2)
FR_SIMD(fit_rows256, SPAN256_TARGET, 1)
#undef FR_SIMD
#endif

SPANFX_VECTORISED static uint64_t fit_rows(raster_ctx *x, const spanfx_setup_out *o, spanfx_walk_edge *lw,
                                           spanfx_walk_edge *rw, int64_t *cl, const int64_t *step_a,
                                           const int64_t *step_b, int64_t j, int64_t end, int32_t prim, uint64_t walk)
{
#if SPANFX_SPAN512
    if (x->span_kernel && x->reg.frac_bits - x->depth->bits >= 1)
        return x->span_kernel == 2 ? fit_rows512(x, FR_ARGS) : fit_rows256(x, FR_ARGS);
#endif
    FR_DISPATCH(0)
}
#undef FR_DISPATCH
#undef FR_FUNCS
#undef FR_LOOP
#undef FR_ARGS

/* A channel's increment g as ramp_store takes it: k g for k in [0, 4), and 4 g */
#if defined(__GNUC__)
typedef uint64_t ramp_u64x4 __attribute__((vector_size(32)));
typedef struct ramp_step {
    ramp_u64x4 k, four;
} ramp_step;
#else
typedef struct ramp_step {
    uint64_t g;
} ramp_step;
#endif

static inline ramp_step ramp_step_of(int64_t g)
{
    const uint64_t ug = (uint64_t)g;
    ramp_step r;
#if defined(__GNUC__)
    r.k = (ramp_u64x4){0, ug, 2 * ug, 3 * ug};
    r.four = (ramp_u64x4){4 * ug, 4 * ug, 4 * ug, 4 * ug};
#else
    r.g = ug;
#endif
    return r;
}

/* dst[k] = v + k g for k in [0, 4 quads), in wrapping uint64 sums: a short span's run of 16 or
 * 32 stores. Four lanes at a time in the compiler's vectors, since gcc 12 -O3 left the plain loop
 * one scalar store a value (in every target clone), and the stores were most of the edge walk's
 * time on a mesh; the lanes' k g made once a call of the row loop (ramp_step_of), not a span. */
FX_ALWAYS_INLINE void ramp_store(int64_t *dst, int64_t v, const ramp_step *g, int quads)
{
#if defined(__GNUC__)
    ramp_u64x4 r = g->k + (uint64_t)v;
    for (int q = 0; q < quads; q++, r += g->four) memcpy(dst + 4 * q, &r, sizeof r);
#else
    for (int k = 0; k < 4 * quads; k++) dst[k] = fx_u2s((uint64_t)v + (uint64_t)k * g->g);
#endif
}

/* Rows [j, end) of a Phong triangle's segment that rows_fit admits, untraced and affine: the edge
 * walk, and each span's adder values, which stay within the register, appended to the fragment
 * block (drawn when full, and when frag_block says), for nch channels (nc > 0: that many, known
 * to the compiler; 0: o->nch). The same values, cycles and counts as span() row by row. Returns
 * the rows' raster cycles. */
FX_ALWAYS_INLINE uint64_t fit_rows_phong_loop(raster_ctx *x, int nc, const spanfx_setup_out *o, spanfx_walk_edge *lw,
                                              spanfx_walk_edge *rw, int64_t *cl, const int64_t *step_a,
                                              const int64_t *step_b, int64_t j, int64_t end, int32_t prim, uint64_t walk)
{
    const phong_ctx *ph = x->ph;
    frag_block *blk = x->blk;
    const int64_t W = x->d->width;
    const int nch = nc > 0 ? nc : o->nch, ppc = x->d->pixels_per_clock;
    const fx_fmt reg = x->reg;
    const uint64_t ii = (uint64_t)ph->ii;
    const int64_t *gx = o->gx;
    int64_t li = lw->i, lr = lw->r, ri = rw->i, rr = rw->r;
    const int64_t lqs = lw->e->qs, lrs = lw->e->rs, lden = lw->e->den, rqs = rw->e->qs, rrs = rw->e->rs,
                  rden = rw->e->den;
    uint64_t cyc = 0, lanes = 0, spans = 0;
    const uint64_t rows = (uint64_t)(end - j);
    /* local copies, which the block's stores cannot alias; a row's step chosen by its carry as an
     * index, not a branch */
    int64_t c[SPANFX_MAX_CHANNELS], step[2][SPANFX_MAX_CHANNELS];
    ramp_step rs[SPANFX_MAX_CHANNELS];
    for (int ch = 0; ch < nch; ch++) {
        c[ch] = cl[ch];
        step[0][ch] = step_a[ch];
        step[1][ch] = step_b[ch];
        rs[ch] = ramp_step_of(gx[ch]);
    }
    for (; j < end; j++) {
        const int64_t a = li < 0 ? 0 : li, b = ri > W ? W : ri;
        uint64_t sc = 0;
        if (a < b) {
            const int64_t n = b - a;
            for (int64_t k0 = 0; k0 < n;) {
                const int64_t m = n - k0 < SPAN_CHUNK - blk->n ? n - k0 : SPAN_CHUNK - blk->n;
                for (int ch = 0; ch < nch; ch++) {
                    const int64_t g = gx[ch];
                    int64_t v = a - li + k0 == 0 ? c[ch] : fx_add_wrap(c[ch], fx_mul_wrap(g, a - li + k0, reg), reg);
                    int64_t *dst = blk->vals[ch] + blk->n;
                    /* a short span inline, a long one by the adder's vector loop: the same values.
                     * A short span takes 16 or 32 stores whatever its length (no branch on it;
                     * the channel's row has room past the chunk, CHUNK_ROW); the values past the
                     * span, in wrapping uint64 sums (they may leave the register), are left for
                     * the next span to overwrite, as no unit reads past a block's n. (A loop four
                     * at a time up to the span's length, gcc 12 -O3 vectorised wrongly for SSE2:
                     * tests/test_bitexact.py draws spans of every length from 1 to 40 in every
                     * build.) */
                    if (m >= 32)
                        spanfx_span_run(v, g, m, reg, dst);
                    else
                        ramp_store(dst, v, &rs[ch], m <= 16 ? 4 : 8);
                }
                blk->seg[blk->nseg].j = j;
                blk->seg[blk->nseg].i0 = a + k0;
                blk->seg[blk->nseg].m = m;
                blk->seg[blk->nseg].prim = prim;
                blk->nseg++;
                blk->n += m;
                k0 += m;
                if (blk->n == SPAN_CHUNK) flush_block(x);
            }
            if (!x->depth) {
                int32_t *ids = id_at(x, j, a);
                for (int64_t k = 0; k < n; k++) ids[k] = prim;
            }
            const uint64_t l = spanfx_cycles_span(n, ppc);
            sc = l * ii;
            lanes += l;
            spans++;
        }
        cyc += sc > walk ? sc : walk;
        const int carry = spanfx_walk_step_regs(&li, &lr, lqs, lrs, lden);
        spanfx_walk_step_regs(&ri, &rr, rqs, rrs, rden);
        for (int ch = 0; ch < nch; ch++) c[ch] = fx_add_wrap(c[ch], step[carry][ch], reg);
    }
    for (int ch = 0; ch < nch; ch++) cl[ch] = c[ch];
    lw->i = li;
    lw->r = lr;
    rw->i = ri;
    rw->r = rr;
    spanfx_counters *cn = x->own;
    SPANFX_COUNT(cn->busy[SPANFX_UNIT_NORMALISE], lanes * (uint64_t)ph->ii_vectors);
    SPANFX_COUNT(cn->busy[SPANFX_UNIT_SHADER], lanes);
    if (ph->mat->has_specular) SPANFX_COUNT(cn->busy[SPANFX_UNIT_POWER], lanes * (uint64_t)ph->ii_power);
    SPANFX_COUNT(cn->busy[SPANFX_UNIT_SPAN_DDA], lanes);
    SPANFX_COUNT(cn->busy[SPANFX_UNIT_OUTPUT], lanes);
    if (x->depth) SPANFX_COUNT(cn->busy[SPANFX_UNIT_DEPTH], lanes);
    SPANFX_COUNT(cn->spans, spans);
    SPANFX_COUNT(cn->busy[SPANFX_UNIT_EDGE_WALK], walk * rows);
    SPANFX_COUNT(cn->scanlines, rows);
    return cyc;
}

/* fit_rows_phong_loop for the usual channel counts: a normal with z, or without. */
SPANFX_VECTORISED static uint64_t fit_rows_phong(raster_ctx *x, const spanfx_setup_out *o, spanfx_walk_edge *lw,
                                                 spanfx_walk_edge *rw, int64_t *cl, const int64_t *step_a,
                                                 const int64_t *step_b, int64_t j, int64_t end, int32_t prim,
                                                 uint64_t walk)
{
    switch (o->nch) {
    case 4: return fit_rows_phong_loop(x, 4, o, lw, rw, cl, step_a, step_b, j, end, prim, walk);
    case 3: return fit_rows_phong_loop(x, 3, o, lw, rw, cl, step_a, step_b, j, end, prim, walk);
    default: return fit_rows_phong_loop(x, 0, o, lw, rw, cl, step_a, step_b, j, end, prim, walk);
    }
}

/* One span [il, ir) on row j with left start values cl: clip, run the DDA, then the quantiser
 * (Gouraud, flat) or the Phong units. Returns the span's cycles. */
static uint64_t span(raster_ctx *x, const spanfx_setup_out *o, int64_t j, int64_t il, int64_t ir,
                     const int64_t cl[SPANFX_MAX_CHANNELS], int32_t prim)
{
    const int64_t W = x->d->width;
    int64_t a = il < 0 ? 0 : il, b = ir > W ? W : ir;
    if (a >= b) return 0;
    int64_t n = b - a;
    spanfx_counters *c = x->c;
    if (x->one_pass) {
        /* a mesh's usual span, decided before anything is counted: otherwise the general path
         * below draws it */
        int64_t st[SPANFX_MAX_CHANNELS];
        const int nv = span_channels(x, o);
        int fits = 1;
        for (int ch = 0; ch < nv; ch++) {
            st[ch] = a == il ? cl[ch] : fx_add_wrap(cl[ch], fx_mul_wrap(o->gx[ch], a - il, x->reg), x->reg);
            const int64_t end = st[ch] + (n - 1) * o->gx[ch];
            fits &= end >= fx_min(x->reg) && end <= fx_max(x->reg);
        }
        for (int ch = 0; fits && ch < x->ncol; ch++) fits = spanfx_quant_linear_fits(&x->q, st[ch], o->gx[ch], n, x->reg);
        if (fits) {
            x->row = j;
            const uint64_t written = gouraud_depth_span(x, st, o->gx, n, j, a, prim);
            const uint64_t lanes = spanfx_cycles_span(n, x->d->pixels_per_clock);
            SPANFX_COUNT(c->busy[SPANFX_UNIT_SPAN_DDA], lanes);
            SPANFX_COUNT(c->busy[SPANFX_UNIT_OUTPUT], lanes);
            SPANFX_COUNT(c->busy[SPANFX_UNIT_DEPTH], lanes);
            SPANFX_COUNT(c->depth_failed, (uint64_t)n - written);
            SPANFX_COUNT(c->spans, 1);
            SPANFX_COUNT(c->pixels_shaded, written);
            return lanes;
        }
    }
    uint16_t *row = rgb_at(x, j, a);
    int64_t vals[SPANFX_MAX_CHANNELS][CHUNK_ROW];
    int64_t start[SPANFX_MAX_CHANNELS];
    const int nv = span_channels(x, o);
    int64_t *tspan = NULL;
    uint64_t wraps = 0;
    for (int ch = 0; ch < nv; ch++) {
        start[ch] = fx_add_wrap(cl[ch], fx_mul_wrap(o->gx[ch], a - il, x->reg), x->reg);
        const uint64_t w = spanfx_span_wraps_inline(start[ch], o->gx[ch], n, x->reg);
        wraps += w;
        SPANFX_COUNT(c->wrap[SPANFX_UNIT_SPAN_DDA], w);
        if (x->tr) {
            int64_t r[8] = {x->prim, j, a, n, ch, fx_width(x->reg), start[ch], o->gx[ch]};
            spanfx_trace_emit(x->tr, SPANFX_TR_SPAN_IN, r);
        }
    }
    /* span DDA records: channel-major over the whole span, as its input records */
    if (x->tr) tspan = spanfx_trace_reserve(x->tr, SPANFX_TR_SPAN, (size_t)(n * nv));
    /* the perspective divider's records, channel-major over the span like the adders' */
    int64_t *tpersp = x->tr && x->pu ? spanfx_trace_reserve(x->tr, SPANFX_TR_PERSP, (size_t)(n * x->na)) : NULL;
    x->row = j;
    const int depth = x->depth != NULL;
    uint64_t written = 0;
    /* Gouraud and flat: the adder and the quantiser fused (the closed form of quant.h). An
     * untraced span that neither wraps nor clamps takes a one-pass kernel instead, with the same
     * codes: tests/test_threads.py and tests/test_vectors_path.py hold the untraced frames to the
     * traced ones, so golden vectors hold what every render draws */
    const int fused = !x->ph && !x->pu;
    frag_block *blk = x->ph && !x->tr ? x->blk : NULL;
    for (int64_t k0 = 0; blk && k0 < n;) {
        const int64_t m = n - k0 < SPAN_CHUNK - blk->n ? n - k0 : SPAN_CHUNK - blk->n;
        for (int ch = 0; ch < nv; ch++)
            spanfx_span_run(fx_add_wrap(start[ch], fx_mul_wrap(o->gx[ch], k0, x->reg), x->reg), o->gx[ch], m, x->reg,
                            blk->vals[ch] + blk->n);
        if (x->pu) {
            int64_t *pout[SPANFX_MAX_CHANNELS];
            for (int ch = 0; ch <= x->na; ch++) pout[ch] = blk->vals[ch] + blk->n;
            spanfx_persp_span(x->pu, start, o->gx, x->na, n, k0, m, pout, &c->sat[SPANFX_UNIT_PERSP]);
        }
        blk->seg[blk->nseg].j = j;
        blk->seg[blk->nseg].i0 = a + k0;
        blk->seg[blk->nseg].m = m;
        blk->seg[blk->nseg].prim = prim;
        blk->nseg++;
        blk->n += m;
        k0 += m;
        if (blk->n == SPAN_CHUNK) flush_block(x);
    }
    int one_pass = fused && depth && !x->tr && wraps == 0;
    for (int ch = 0; one_pass && ch < x->ncol; ch++)
        one_pass = spanfx_quant_linear_fits(&x->q, start[ch], o->gx[ch], n, x->reg);
    if (one_pass) written = gouraud_depth_span(x, start, o->gx, n, j, a, prim);
    int linear = fused && !depth && !x->tr && wraps == 0 && x->ncol == 3;
    for (int ch = 0; linear && ch < 3; ch++)
        linear = spanfx_quant_linear_fits(&x->q, start[ch], o->gx[ch], n, x->reg);
    if (linear) {
        gouraud_span(x, start, o->gx, n, row);
    } else if (fused && !depth) {
        for (int ch = 0; ch < x->ncol; ch++)
            spanfx_quant_span(&x->q, start[ch], o->gx[ch], n, x->reg, row + ch, 3, &c->sat[SPANFX_UNIT_OUTPUT]);
        if (x->ncol == 1) grey_to_rgb(row, n);
    }
    for (int64_t k0 = 0; k0 < (!blk && !one_pass && (x->ph || x->pu || x->tr || depth) ? n : 0); k0 += SPAN_CHUNK) {
        int64_t m = n - k0 < SPAN_CHUNK ? n - k0 : SPAN_CHUNK;
        x->x0 = a + k0;
        /* the adder outputs: z, the Phong units' input, and the records */
        for (int ch = 0; ch < nv; ch++) {
            if (fused && ch != x->zch && !tspan) continue;
            int64_t s0 = fx_add_wrap(start[ch], fx_mul_wrap(o->gx[ch], k0, x->reg), x->reg);
            spanfx_span_run(s0, o->gx[ch], m, x->reg, vals[ch]);
            if (tspan)
                for (int64_t k = 0; k < m; k++) {
                    int64_t *r = tspan + (ch * n + k0 + k) * 5;
                    r[0] = x->prim;
                    r[1] = j;
                    r[2] = a + k0 + k;
                    r[3] = ch;
                    r[4] = vals[ch][k];
                }
        }
        /* the divider's a = A / Q replace the adders' A for the units after it; the records above
         * are the adders' */
        if (x->pu) {
            int64_t *pout[SPANFX_MAX_CHANNELS];
            for (int ch = 0; ch <= x->na; ch++) pout[ch] = vals[ch];
            /* the divider's records: its inputs now, its outputs once divided */
            for (int ch = 0; tpersp && ch < x->na; ch++)
                for (int64_t k = 0; k < m; k++) {
                    int64_t *r = tpersp + (ch * n + k0 + k) * 7;
                    r[0] = x->prim;
                    r[1] = j;
                    r[2] = a + k0 + k;
                    r[3] = ch;
                    r[4] = vals[ch][k];
                    r[5] = vals[x->na][k];
                }
            spanfx_persp_span(x->pu, start, o->gx, x->na, n, k0, m, pout, &c->sat[SPANFX_UNIT_PERSP]);
            for (int ch = 0; tpersp && ch < x->na; ch++)
                for (int64_t k = 0; k < m; k++) tpersp[(ch * n + k0 + k) * 7 + 6] = vals[ch][k];
        }
        uint16_t chunk[SPAN_CHUNK * 3];
        if (x->ph) {
            phong_chunk(x, vals, m, depth ? chunk : row + k0 * 3);
        } else if (x->pu) {
            const int g = x->ncol > 1;
            const int64_t *const v3[3] = {vals[0], vals[g], vals[2 * g]};
            spanfx_quant_rgb(&x->q, v3, x->ncol, m, depth ? chunk : row + k0 * 3, &c->sat[SPANFX_UNIT_OUTPUT]);
        } else if (depth) {
            for (int ch = 0; ch < x->ncol; ch++) {
                int64_t s0 = fx_add_wrap(start[ch], fx_mul_wrap(o->gx[ch], k0, x->reg), x->reg);
                spanfx_quant_span(&x->q, s0, o->gx[ch], m, x->reg, chunk + ch, 3, &c->sat[SPANFX_UNIT_OUTPUT]);
            }
            if (x->ncol == 1) grey_to_rgb(chunk, m);
        }
        if (depth) written += depth_test(x, vals[x->zch], m, j, a + k0, chunk, prim);
    }
    if (!depth) {
        int32_t *ids = id_at(x, j, a);
        for (int64_t k = 0; k < n; k++) ids[k] = prim;
    }
    if (x->tr && !depth) /* with a depth unit, the test emits the writes that pass */
        for (int64_t k = 0; k < n; k++) {
            int64_t r[6] = {x->prim, j, a + k, row[k * 3], row[k * 3 + 1], row[k * 3 + 2]};
            spanfx_trace_emit(x->tr, SPANFX_TR_PIXEL, r);
        }
    uint64_t lanes = spanfx_cycles_span(n, x->d->pixels_per_clock);
    uint64_t cyc = lanes;
    if (x->ph) {
        phong_ctx *ph = x->ph;
        cyc = lanes * (uint64_t)ph->ii;
        SPANFX_COUNT(c->busy[SPANFX_UNIT_NORMALISE], lanes * (uint64_t)ph->ii_vectors);
        SPANFX_COUNT(c->busy[SPANFX_UNIT_SHADER], lanes);
        if (ph->mat->has_specular) SPANFX_COUNT(c->busy[SPANFX_UNIT_POWER], lanes * (uint64_t)ph->ii_power);
    }
    if (x->pu) {
        const uint64_t pc = spanfx_persp_span_cycles(x->pu, n, x->d->pixels_per_clock);
        SPANFX_COUNT(c->busy[SPANFX_UNIT_PERSP], pc);
        if (pc > cyc) cyc = pc;
    }
    SPANFX_COUNT(c->busy[SPANFX_UNIT_SPAN_DDA], lanes);
    SPANFX_COUNT(c->busy[SPANFX_UNIT_OUTPUT], lanes);
    if (depth) SPANFX_COUNT(c->busy[SPANFX_UNIT_DEPTH], lanes);
    if (depth && !blk) SPANFX_COUNT(c->depth_failed, (uint64_t)n - written);
    SPANFX_COUNT(c->spans, 1);
    if (!blk) SPANFX_COUNT(c->pixels_shaded, depth ? written : (uint64_t)n); /* a block counts them when drawn */
    return cyc;
}

/* Walks rows [r0, r1) between a left and a right edge. `left_fresh`: the left edge starts in
 * this segment, so its start values are loaded from the plane; otherwise cl carries on.
 * Returns the segment's raster cycles. */
static uint64_t segment(raster_ctx *x, const spanfx_setup_out *o, const spanfx_edge *le,
                        const spanfx_edge *re, int64_t r0, int64_t r1, int left_fresh,
                        spanfx_walk_edge *lw, spanfx_walk_edge *rw, int64_t cl[SPANFX_MAX_CHANNELS],
                        int32_t prim)
{
    const spanfx_design *d = x->d;
    int64_t H = d->height;
    if (r0 < 0) r0 = 0;
    if (r1 > H) r1 = H;
    if (r0 >= r1 || r0 >= x->y1) return 0; /* nothing of the segment in this band, nor of what follows */
    uint64_t cyc = 0;
    if (left_fresh || lw->e != le) {
        const int own = row_owned(x, r0);
        spanfx_counters *c0 = own ? x->own : x->scratch;
        spanfx_walk_init(lw, le, r0, d->subpixel_bits);
        spanfx_setup_start(x->su, o, lw->i, r0, cl, c0);
        x->fit = 0;
        uint64_t load = 1u + (uint64_t)o->nch;
        SPANFX_COUNT(c0->busy[SPANFX_UNIT_EDGE_WALK], load);
        if (own) cyc += load;
    }
    if (rw->e != re) spanfx_walk_init(rw, re, r0, d->subpixel_bits);
    int64_t step_a[SPANFX_MAX_CHANNELS], step_b[SPANFX_MAX_CHANNELS];
    for (int ch = 0; ch < o->nch; ch++) {
        step_a[ch] = fx_add_wrap(o->gy[ch], fx_mul_wrap(o->gx[ch], le->qs, x->reg), x->reg);
        step_b[ch] = fx_add_wrap(step_a[ch], o->gx[ch], x->reg);
    }
    const uint64_t walk = (uint64_t)d->scanline_cycles;
    spanfx_counters *c = x->own;
    x->c = c;
    int64_t j = r0;
    if (j < x->y0) {
        /* Rows above the band: the registers at its first row without walking there. The
         * walker's registers are those of a fresh initialisation (edgewalk.h); the start values,
         * advanced by step_a a row and gx a carry in the same modular adder, are the sum of the
         * steps. */
        const int64_t to = r1 < x->y0 ? r1 : x->y0, i0 = lw->i, k = to - j;
        spanfx_walk_init(lw, le, to, d->subpixel_bits);
        spanfx_walk_init(rw, re, to, d->subpixel_bits);
        const int64_t carries = lw->i - i0 - k * le->qs;
        for (int ch = 0; ch < o->nch; ch++)
            cl[ch] = fx_add_wrap(fx_add_wrap(cl[ch], fx_mul_wrap(step_a[ch], k, x->reg), x->reg),
                                 fx_mul_wrap(o->gx[ch], carries, x->reg), x->reg);
        j = to;
    }
    /* a segment reaching below the band stops at its end: the next segment lies below too */
    const int64_t end = r1 < x->y1 ? r1 : x->y1;
    /* the left edge's values go on from the last segment's, the same linear function over the
     * same triangle, unless they were loaded afresh above */
    if ((x->one_pass || x->phong_rows) && j < end && !x->fit) {
        const int level = rows_fit(x, o, cl, lw->i, j);
        x->fit = level ? level : -1;
    }
    if (j < end && (x->one_pass ? x->fit > 0 : x->phong_rows && x->fit == 2))
        return cyc + (x->one_pass ? fit_rows(x, o, lw, rw, cl, step_a, step_b, j, end, prim, walk)
                                  : fit_rows_phong(x, o, lw, rw, cl, step_a, step_b, j, end, prim, walk));
    for (; j < end; j++) {
        if (x->tr) {
            int64_t r[4] = {x->prim, j, lw->i, rw->i};
            spanfx_trace_emit(x->tr, SPANFX_TR_EDGE, r);
            for (int ch = 0; ch < span_channels(x, o); ch++) {
                int64_t e[4] = {x->prim, j, ch, cl[ch]};
                spanfx_trace_emit(x->tr, SPANFX_TR_EDGE_ATTR, e);
            }
        }
        uint64_t sc = span(x, o, j, lw->i, rw->i, cl, prim);
        cyc += sc > walk ? sc : walk;
        SPANFX_COUNT(c->busy[SPANFX_UNIT_EDGE_WALK], walk);
        SPANFX_COUNT(c->scanlines, 1);
        /* Stepping past the last row leaves a continuing edge ready for the next segment. */
        int carry = spanfx_walk_step(lw);
        spanfx_walk_step(rw);
        for (int ch = 0; ch < o->nch; ch++)
            cl[ch] = fx_add_wrap(cl[ch], carry ? step_b[ch] : step_a[ch], x->reg);
    }
    return cyc;
}

/* Setup's output records of polygon `prim`: its rows, then each edge of the two chains with
 * its rows and, per channel, its value at the top vertex and step per scanline. */
static void trace_poly_setup(spanfx_trace *tr, int64_t prim, int ok, const spanfx_poly_out *po)
{
    int64_t out[6] = {prim, ok, 0, ok ? po->row_top : 0, ok ? po->row_top : 0, ok ? po->row_end : 0};
    spanfx_trace_emit(tr, SPANFX_TR_SETUP_OUT, out);
    if (!ok) return;
    for (int side = 0; side < 2; side++) {
        const spanfx_poly_chain *ch = side ? &po->right : &po->left;
        for (int k = 0; k < ch->n; k++) {
            const spanfx_poly_edge *e = &ch->edge[k];
            int64_t r[5] = {prim, side, k, e->row_top, e->row_end};
            spanfx_trace_emit(tr, SPANFX_TR_POLY_EDGE, r);
            for (int c = 0; c < po->nch; c++) {
                int64_t a[6] = {prim, side, k, c, e->fa[c], e->gy[c]};
                spanfx_trace_emit(tr, SPANFX_TR_POLY_EDGE_ATTR, a);
            }
        }
    }
}

/* A convex polygon by the scanline method (polygon.h). Returns its raster cycles; *setup gets
 * its setup cycles. */
static uint64_t polygon(raster_ctx *x, const int64_t *px, const int64_t *py, int nv, const int64_t *attr, int nch,
                        int zch, const int64_t *flat, int32_t prim, uint64_t *setup)
{
    const spanfx_design *d = x->d;
    spanfx_counters *c = x->c;
    spanfx_poly_out po;
    const int interp = attr != NULL;
    const uint64_t recip = (uint64_t)spanfx_recip_cycles(&x->su->recip);
    /* vertex sort and edge dividers as for triangles; per edge one reciprocal and nch products */
    *setup = spanfx_cycles_setup(d, &x->su->recip, 0) + (interp ? (uint64_t)nv * (recip + (uint64_t)nch) : 0);
    const int ok = spanfx_poly_setup(x->su, nv, px, py, attr, nch, zch, flat, &po, c);
    if (x->tr) trace_poly_setup(x->tr, x->prim, ok, &po);
    if (!ok) {
        SPANFX_COUNT(c->prims_degenerate, 1);
        return 0;
    }
    c = x->own;
    const int64_t H = d->height;
    int64_t r0 = po.row_top < 0 ? 0 : po.row_top, r1 = po.row_end > H ? H : po.row_end;
    int li = 0, ri = 0;
    spanfx_walk_edge lw = {NULL, 0, 0}, rw = {NULL, 0, 0};
    int64_t fl[SPANFX_MAX_CHANNELS] = {0}, fr[SPANFX_MAX_CHANNELS] = {0}, start[SPANFX_MAX_CHANNELS] = {0};
    spanfx_setup_out view;
    view.nch = po.nch;
    for (int k = 0; k < SPANFX_MAX_CHANNELS; k++) view.gx[k] = 0;
    const uint64_t walk = (uint64_t)d->scanline_cycles + (interp ? recip + (uint64_t)nch : 0);
    uint64_t cyc = 0;
    for (int64_t j = r0; j < r1; j++) {
        while (li < po.left.n && po.left.edge[li].row_end <= j) li++;
        while (ri < po.right.n && po.right.edge[ri].row_end <= j) ri++;
        if (li >= po.left.n || ri >= po.right.n) break;
        if (j >= x->y1) break; /* the rest is other bands' */
        const spanfx_poly_edge *le = &po.left.edge[li], *re = &po.right.edge[ri];
        const int own = row_owned(x, j);
        spanfx_counters *cj = own ? c : x->scratch;
        if (lw.e != &le->e) {
            spanfx_walk_init(&lw, &le->e, j, d->subpixel_bits);
            spanfx_poly_edge_values(x->su, le, po.nch, j, fl, cj);
        }
        if (rw.e != &re->e) {
            spanfx_walk_init(&rw, &re->e, j, d->subpixel_bits);
            spanfx_poly_edge_values(x->su, re, po.nch, j, fr, cj);
        }
        if (!own) {
            spanfx_walk_step(&lw);
            spanfx_walk_step(&rw);
            for (int k = 0; k < po.nch; k++) {
                fl[k] = fx_add_wrap(fl[k], le->gy[k], x->reg);
                fr[k] = fx_add_wrap(fr[k], re->gy[k], x->reg);
            }
            continue;
        }
        x->c = c;
        uint64_t sc = 0;
        if (x->tr) {
            int64_t r[4] = {x->prim, j, lw.i, rw.i};
            spanfx_trace_emit(x->tr, SPANFX_TR_EDGE, r);
        }
        if (lw.i < rw.i) {
            int spanning = 1;
            if (!interp)
                for (int k = 0; k < 3; k++) start[k] = po.c0[k];
            else
                spanning = spanfx_poly_span(x->su, po.nch, le, &lw, fl, re, &rw, fr, view.gx, start, c);
            if (x->tr && spanning)
                for (int ch = 0; ch < span_channels(x, &view); ch++) {
                    int64_t e[4] = {x->prim, j, ch, start[ch]};
                    spanfx_trace_emit(x->tr, SPANFX_TR_EDGE_ATTR, e);
                    if (interp) {
                        int64_t g[6] = {x->prim, j, ch, fl[ch], fr[ch], view.gx[ch]};
                        spanfx_trace_emit(x->tr, SPANFX_TR_POLY_SPAN, g);
                    }
                }
            if (spanning) sc = span(x, &view, j, lw.i, rw.i, start, prim);
        }
        cyc += sc > walk ? sc : walk;
        SPANFX_COUNT(c->busy[SPANFX_UNIT_EDGE_WALK], walk);
        SPANFX_COUNT(c->scanlines, 1);
        spanfx_walk_step(&lw);
        spanfx_walk_step(&rw);
        for (int k = 0; k < po.nch; k++) {
            fl[k] = fx_add_wrap(fl[k], le->gy[k], x->reg);
            fr[k] = fx_add_wrap(fr[k], re->gy[k], x->reg);
        }
    }
    return cyc;
}

/* Loads the material table into registers and one power unit per material. Returns 0, or -1
 * when memory for the power units cannot be had. */
static int phong_begin(phong_ctx *ph, const spanfx_design *d, const spanfx_stream *s, int ncol,
                       spanfx_material_regs **mats)
{
    spanfx_norm_init(&ph->norm, d);
    spanfx_shader_init(&ph->shader, d, (int)s->n_lights, s->light_q, s->half_q, ncol);
    spanfx_quant_init(&ph->q, d->shade_frac_bits, d->out_bits, (fx_round)d->out_round);
    const int64_t nm = s->n_materials, nl = s->n_lights;
    ph->power = malloc((size_t)nm * sizeof *ph->power);
    *mats = malloc((size_t)nm * sizeof **mats);
    if (!ph->power || !*mats) return -1;
    for (int64_t m = 0; m < nm; m++) {
        spanfx_material_regs *r = &(*mats)[m];
        memset(r, 0, sizeof *r);
        for (int ch = 0; ch < 3; ch++) r->ambient[ch] = s->mat_ambient_q[m * 3 + ch];
        for (int64_t k = 0; k < nl; k++)
            for (int ch = 0; ch < 3; ch++) {
                r->diffuse[k][ch] = s->mat_diffuse_q[(m * nl + k) * 3 + ch];
                r->specular[k][ch] = s->mat_specular_q[(m * nl + k) * 3 + ch];
                r->has_specular |= r->specular[k][ch] != 0;
            }
        spanfx_power_init(&ph->power[m], d);
        spanfx_power_load(&ph->power[m], s->mat_shininess[m]);
    }
    ph->n_interp = 0;
    for (int k = 0; k < SPANFX_MAX_LIGHTS; k++) {
        ph->interp[k] = k < nl && s->light_interp[k];
        ph->n_interp += ph->interp[k];
    }
    ph->nch = 3 + 6 * ph->n_interp;
    /* Pipelined: one normaliser per vector. Iterative: one normaliser takes the vectors in turn. */
    ph->ii_norm = spanfx_norm_cycles(&ph->norm, d->norm_pipelined);
    ph->ii_vectors = d->norm_pipelined ? ph->ii_norm : ph->ii_norm * (1 + 2 * ph->n_interp);
    return 0;
}

/* Gathers the Phong attribute rows of a triangle's vertices: normal, then L and H of each
 * interpolated light. */
static void phong_attr(const phong_ctx *ph, const spanfx_stream *s, int64_t v, int nv, int64_t *attr)
{
    const int64_t nl = s->n_lights;
    for (int k = 0; k < nv; k++) {
        int64_t *row = attr + k * ph->nch;
        const int64_t vk = v + k;
        for (int i = 0; i < 3; i++) row[i] = s->normal_q[vk * 3 + i];
        int base = 3;
        for (int64_t l = 0; l < nl; l++) {
            if (!ph->interp[l]) continue;
            for (int i = 0; i < 3; i++) {
                row[base + i] = s->vlight_q[(vk * nl + l) * 3 + i];
                row[base + 3 + i] = s->vhalf_q[(vk * nl + l) * 3 + i];
            }
            base += 6;
        }
    }
}

/* Frame-constant records: lights, then each material with each light. */
static void trace_frame(spanfx_trace *tr, const spanfx_stream *s)
{
    const int64_t nl = s->n_lights;
    for (int64_t k = 0; k < nl; k++) {
        int64_t r[8] = {k, s->light_interp[k], 0, 0, 0, 0, 0, 0};
        for (int i = 0; i < 3; i++) {
            r[2 + i] = s->light_q[k * 3 + i];
            r[5 + i] = s->half_q[k * 3 + i];
        }
        spanfx_trace_emit(tr, SPANFX_TR_LIGHT, r);
    }
    for (int64_t m = 0; m < s->n_materials; m++)
        for (int64_t k = 0; k < (nl > 0 ? nl : 1); k++) {
            int64_t r[12] = {m, k, s->mat_shininess[m], 0, 0, 0, 0, 0, 0, 0, 0, 0};
            for (int i = 0; i < 3; i++) {
                r[3 + i] = s->mat_ambient_q[m * 3 + i];
                r[6 + i] = nl > 0 ? s->mat_diffuse_q[(m * nl + k) * 3 + i] : 0;
                r[9 + i] = nl > 0 ? s->mat_specular_q[(m * nl + k) * 3 + i] : 0;
            }
            spanfx_trace_emit(tr, SPANFX_TR_MATERIAL, r);
        }
}

/* Setup's input records of primitive p: its vertices and their attribute codes (nch channels
 * of attr, or the ncol flat colours), and with the perspective divider (persp) their 1/w. */
static void trace_setup_in(spanfx_trace *tr, const spanfx_stream *s, int64_t p, const int64_t *attr, int nch, int ncol,
                           int persp)
{
    const int64_t v = s->prim_offsets[p];
    const int nv = (int)(s->prim_offsets[p + 1] - v);
    const int mode = s->prim_shading[p];
    int64_t in[10] = {p, mode, mode == SPANFX_SHADE_PHONG ? s->prim_material[p] : 0, nv, 0, 0, 0, 0, 0, 0};
    for (int k = 0; k < 3; k++) {
        in[4 + 2 * k] = s->xq[v + k];
        in[5 + 2 * k] = s->yq[v + k];
    }
    spanfx_trace_emit(tr, SPANFX_TR_SETUP_IN, in);
    for (int k = 3; k < nv; k++) {
        int64_t r[4] = {p, k, s->xq[v + k], s->yq[v + k]};
        spanfx_trace_emit(tr, SPANFX_TR_SETUP_VERTEX_IN, r);
    }
    const int n = attr ? nch : ncol;
    for (int ch = 0; ch < n; ch++) {
        int64_t a[5] = {p, ch, 0, 0, 0};
        for (int k = 0; k < 3; k++) a[2 + k] = attr ? attr[k * nch + ch] : s->flat_q[p * 3 + ch];
        spanfx_trace_emit(tr, SPANFX_TR_SETUP_ATTR_IN, a);
        for (int k = 3; k < nv; k++) {
            int64_t r[4] = {p, ch, k, attr ? attr[k * nch + ch] : s->flat_q[p * 3 + ch]};
            spanfx_trace_emit(tr, SPANFX_TR_SETUP_ATTR_VERTEX_IN, r);
        }
    }
    for (int k = 0; persp && k < nv; k++) {
        int64_t r[3] = {p, k, s->invw_q[v + k]};
        spanfx_trace_emit(tr, SPANFX_TR_SETUP_INVW_IN, r);
    }
}

/* Setup's input and output records of a triangle p: the boundary codes in (attr, nch, and 1/w with
 * the divider), the planes out (o's channels: with the divider, a q of each and q). */
static void trace_setup(spanfx_trace *tr, const spanfx_stream *s, int64_t p, const int64_t *attr, int nch,
                        int ncol, int persp, int ok, const spanfx_setup_out *o)
{
    trace_setup_in(tr, s, p, attr, nch, ncol, persp);
    const int n = o->nch > 0 ? o->nch : ncol;
    int64_t out[6] = {p, ok, ok ? o->long_is_left : 0, ok ? o->row_top : 0, ok ? o->row_mid : 0, ok ? o->row_end : 0};
    spanfx_trace_emit(tr, SPANFX_TR_SETUP_OUT, out);
    if (!ok) return;
    for (int ch = 0; ch < n; ch++) {
        int64_t g[5] = {p, ch, o->c0[ch], o->gx[ch], o->gy[ch]};
        spanfx_trace_emit(tr, SPANFX_TR_SETUP_ATTR_OUT, g);
    }
}

/* The event counters of a thread at a moment: a primitive's events are what changes from the
 * snapshot before its visit (the rest of the counters is not copied: a mesh has a visit per
 * primitive and band). */
typedef struct event_snap {
    uint64_t sat[SPANFX_UNIT_COUNT], wrap[SPANFX_UNIT_COUNT], norm_degenerate;
} event_snap;

static void event_snapshot(event_snap *e, const spanfx_counters *c)
{
    memcpy(e->sat, c->sat, sizeof e->sat);
    memcpy(e->wrap, c->wrap, sizeof e->wrap);
    e->norm_degenerate = c->norm_degenerate;
}

/* The events since a snapshot, as a prim_events mask (engine.h). */
static uint16_t events_since(const event_snap *before, const spanfx_counters *now)
{
    unsigned m = 0;
    for (int u = 0; u < SPANFX_UNIT_COUNT; u++)
        if (now->sat[u] != before->sat[u] || now->wrap[u] != before->wrap[u]) m |= 1u << u;
    if (now->norm_degenerate != before->norm_degenerate) m |= SPANFX_EV_DEGENERATE;
    return (uint16_t)m;
}

/* What every thread of a frame reads, and the per-primitive setup cycles each primitive's
 * owner writes. */
typedef struct engine_shared {
    const spanfx_design *d;
    const spanfx_stream *s;
    uint16_t *rgb;
    int32_t *prim_id;
    spanfx_trace *tr;
    const spanfx_presence *pr;
    const spanfx_setup_unit *su_color, *su_normal;
    const phong_ctx *ph;              /* NULL without Phong primitives */
    const spanfx_material_regs *mats;
    int depth;                        /* the chip has a depth unit */
    uint64_t *setup_cycles;           /* n_prims */
    int nt;
    int64_t band_rows, n_bands;
    const int64_t *bin_start;         /* n_bands + 1: band b's primitives are bin[bin_start[b] ..) */
    const int64_t *band_cols;         /* 2 n_bands: band b's primitives may draw from column [2 b] up to [2 b + 1] */
    /* A visit is a primitive drawn on one band's rows; a band's visits are consecutive, and
     * what each visit reads and writes besides the stream lies in these arrays in that order, so
     * that a band walks them front to back (its primitives lie scattered over the stream) */
    const int64_t *bin;               /* the visit's primitive; in stream order within each band */
    const uint8_t *visit_own;         /* the visit counts the primitive's setup */
    uint64_t *visit_raster;           /* its raster cycles */
    uint8_t *visit_drew;              /* it drew a span */
    uint16_t *visit_events;           /* its events, or NULL */
    const struct prim_rec *recs;      /* n_prims, or NULL (traced and perspective frames) */
    atomic_llong *next_band;          /* the next band a thread takes */
    /* interp = perspective (persp.h): setup taking premultiplied codes in the accumulator
     * format, and the dividers; NULL when affine */
    const spanfx_setup_unit *su_pcolor, *su_pnormal;
    const spanfx_persp_unit *pu_color, *pu_normal;
} engine_shared;

typedef struct engine_thread {
    const engine_shared *sh;
    spanfx_counters own, scratch;
    spanfx_depth_unit depth;          /* a band of rows of z-buffer, when the chip has the unit */
    /* a band of rows of colour codes and ids, copied to the frame when the band is done (NULL:
     * the band is drawn in the frame) */
    uint16_t *band_rgb;
    int32_t *band_ids;
    void *mem;                        /* band memory (mem_take): colour codes, ids, z */
    size_t mem_bytes;
} engine_thread;

/* The threads' band memory, kept from frame to frame. Memory the process has just mapped costs a
 * page fault at the first touch of each page: with fresh band buffers each frame, a clock around
 * each band showed 0.3 ms (one thread) and 1.7 ms (a second thread) more in the first band of
 * the teapot at 1920x1080, a frame of 6 ms. At most MEM_KEEP blocks of at most MEM_KEEP_BYTES are kept (a
 * band's are below 2 MB; a traced frame's one band may be the whole frame) and reused by any
 * frame of any caller; the rest are freed. */
enum { MEM_KEEP = 8, CACHE_LINE = 64 };
#define MEM_KEEP_BYTES ((size_t)8 << 20)
static pthread_mutex_t mem_lock = PTHREAD_MUTEX_INITIALIZER;
static struct {
    void *p;
    size_t bytes;
} mem_kept[MEM_KEEP];
static int mem_n;

/* bytes rounded up to whole cache lines */
static size_t cache_lines(size_t bytes)
{
    return (bytes + CACHE_LINE - 1) & ~(size_t)(CACHE_LINE - 1);
}

/* A block of at least `bytes`, on a cache line's boundary, or NULL when memory runs out; *got
 * its size. */
static void *mem_take(size_t bytes, size_t *got)
{
    pthread_mutex_lock(&mem_lock);
    for (int k = 0; k < mem_n; k++)
        if (mem_kept[k].bytes >= bytes) {
            void *p = mem_kept[k].p;
            *got = mem_kept[k].bytes;
            mem_kept[k] = mem_kept[--mem_n];
            pthread_mutex_unlock(&mem_lock);
            return p;
        }
    pthread_mutex_unlock(&mem_lock);
    const size_t n = bytes ? cache_lines(bytes) : CACHE_LINE;
    void *p = aligned_alloc(CACHE_LINE, n);
    *got = p ? n : 0;
    return p;
}

static void mem_give(void *p, size_t bytes)
{
    if (!p) return;
    if (bytes <= MEM_KEEP_BYTES) {
        pthread_mutex_lock(&mem_lock);
        if (mem_n < MEM_KEEP) {
            mem_kept[mem_n].p = p;
            mem_kept[mem_n++].bytes = bytes;
            p = NULL;
        }
        pthread_mutex_unlock(&mem_lock);
    }
    free(p);
}

/* The bands [*b0, *b1] primitive p may reach (its rows, whose pixel centres lie within its y
 * extent), and the band that counts its setup, *bown: that of the first of those rows within
 * the frame, or of the frame's edge row nearest a primitive wholly outside (then the primitive is
 * binned in that band alone). */
/* The least and greatest of primitive p's vertex coordinates q (the stream's xq or yq) */
static void prim_extent(const spanfx_stream *s, const int64_t *q, int64_t p, int64_t *lo, int64_t *hi)
{
    const int64_t v = s->prim_offsets[p], nv = s->prim_offsets[p + 1] - v;
    *lo = *hi = q[v];
    for (int64_t k = 1; k < nv; k++) {
        *lo = q[v + k] < *lo ? q[v + k] : *lo;
        *hi = q[v + k] > *hi ? q[v + k] : *hi;
    }
}

static void prim_bands(const spanfx_design *d, const spanfx_stream *s, int64_t p, int64_t rows, int64_t *b0,
                       int64_t *b1, int64_t *bown)
{
    const int64_t H = d->height;
    int64_t ymin, ymax;
    prim_extent(s, s->yq, p, &ymin, &ymax);
    /* the rows setup gives it, [lo, hi] (triangles and polygons alike: setup.h, polygon.h) */
    const int64_t h = INT64_C(1) << d->subpixel_bits;
    const int64_t lo = spanfx_row_at_or_below(2 * ymin, h, 2 * h), hi = spanfx_row_at_or_below(2 * ymax, h, 2 * h) - 1;
    const int64_t jown = lo < 0 ? 0 : lo >= H ? H - 1 : lo, jlo = lo < 0 ? 0 : lo, jhi = hi >= H ? H - 1 : hi;
    *bown = jown / rows;
    *b0 = jlo <= jhi ? jlo / rows : *bown;
    *b1 = jlo <= jhi ? jhi / rows : *bown;
}

/* The columns [*c0, *c1) within the frame that primitive p may draw: a pixel is drawn where its
 * centre lies within the primitive, so within its x extent, widened here by two pixels a side */
static void prim_columns(const spanfx_design *d, const spanfx_stream *s, int64_t p, int64_t *c0, int64_t *c1)
{
    int64_t xmin, xmax;
    prim_extent(s, s->xq, p, &xmin, &xmax);
    const int64_t lo = fx_floor_shr(xmin, d->subpixel_bits) - 2, hi = fx_floor_shr(xmax, d->subpixel_bits) + 3;
    *c0 = lo < 0 ? 0 : lo > d->width ? d->width : lo;
    *c1 = hi < 0 ? 0 : hi > d->width ? d->width : hi;
}

/* The boundary codes setup takes from a Gouraud or flat primitive p (vertices v.., nv of them):
 * the colour rows (one grey channel, or three), then z when the chip has the depth unit, where a
 * flat primitive's constant colour rides as channels of their own; *nch and *zch (-1 without z)
 * say which. Returns the rows: `rows` filled in, or the stream's own colour rows where they are
 * the rows and `copy` is 0, or NULL for a flat primitive without the depth unit. */
static int color_channels(int mode, int ncol, int depth, int *nch, int *zch)
{
    const int nc = mode == SPANFX_SHADE_GOURAUD || depth ? ncol : 0;
    *nch = nc + (depth != 0);
    *zch = depth ? nc : -1;
    return nc;
}

static const int64_t *color_attr(const spanfx_stream *s, int64_t p, int64_t v, int nv, int mode, int ncol, int depth,
                                 int copy, int64_t *rows, int *nch, int *zch)
{
    const int nc = color_channels(mode, ncol, depth, nch, zch), w = *nch;
    if (w == 0) return NULL;
    if (mode == SPANFX_SHADE_GOURAUD && nc == 3 && !depth && !copy) return s->color_q + v * 3;
    for (int k = 0; k < nv; k++) {
        const int64_t *c = mode == SPANFX_SHADE_GOURAUD ? s->color_q + (v + k) * 3 : s->flat_q + p * 3;
        for (int ch = 0; ch < nc; ch++) rows[k * w + ch] = c[ch];
        if (depth) rows[k * w + nc] = s->zq[v + k];
    }
    return rows;
}

/* A triangle's stream codes in one place (kind 1; 0: any other primitive, read from the stream
 * at its visit): a band's primitives lie scattered over the stream, whose arrays would each be
 * read at another place per visit. Built once a frame in stream order. A Phong triangle has one
 * when no light's vectors are interpolated (its rows are the normal and z). */
typedef struct prim_rec {
    int kind, mode;
    int32_t material;                 /* a Phong triangle's */
    int64_t x[3], y[3];
    int64_t attr[3 * 4];              /* color_attr's rows, or a Phong triangle's normal and z (when
                                       * the chip has the depth unit); a flat triangle's colour
                                       * without depth */
} prim_rec;

/* phong_nch: the Phong units' channels (phong_ctx), 0 without Phong primitives */
static void prim_rec_fill(prim_rec *r, const spanfx_stream *s, int64_t p, int ncol, int depth, int phong_nch)
{
    const int64_t v = s->prim_offsets[p];
    const int nv = (int)(s->prim_offsets[p + 1] - v), mode = s->prim_shading[p];
    r->kind = nv == 3 && (mode != SPANFX_SHADE_PHONG || phong_nch == 3);
    r->mode = mode;
    r->material = mode == SPANFX_SHADE_PHONG ? s->prim_material[p] : 0;
    if (!r->kind) return;
    for (int k = 0; k < 3; k++) {
        r->x[k] = s->xq[v + k];
        r->y[k] = s->yq[v + k];
    }
    if (mode == SPANFX_SHADE_PHONG) {
        /* phong_attr's rows, z last (draw_prim) */
        const int w = 3 + (depth != 0);
        for (int k = 0; k < 3; k++) {
            for (int i = 0; i < 3; i++) r->attr[k * w + i] = s->normal_q[(v + k) * 3 + i];
            if (depth) r->attr[k * w + 3] = s->zq[v + k];
        }
        return;
    }
    int nch, zch;
    if (!color_attr(s, p, v, 3, mode, ncol, depth, 1, r->attr, &nch, &zch))
        for (int ch = 0; ch < 3; ch++) r->attr[ch] = s->flat_q[p * 3 + ch];
}

/* Primitives [p0, p1) of a frame's, on one of its threads: the bands each may reach and the one
 * that counts its setup (prim_bands: band[5 p ..]) and the columns it may draw (prim_columns:
 * band[5 p + 3 ..]), each band's count of them (count[b]), and their records when recs is not
 * NULL. */
typedef struct prim_share {
    prim_rec *recs;
    const spanfx_design *d;
    const spanfx_stream *s;
    int64_t p0, p1, rows;
    int64_t *band, *count;
    int ncol, depth, phong_nch;
} prim_share;

static void prim_share_run(const prim_share *r)
{
    for (int64_t p = r->p0; p < r->p1; p++) {
        int64_t *b = r->band + 5 * p;
        prim_bands(r->d, r->s, p, r->rows, &b[0], &b[1], &b[2]);
        prim_columns(r->d, r->s, p, &b[3], &b[4]);
        for (int64_t k = b[0]; k <= b[1]; k++) r->count[k]++;
        if (r->recs) prim_rec_fill(&r->recs[p], r->s, p, r->ncol, r->depth, r->phong_nch);
    }
}

/* A thread waiting for another spins: each has a core of its own when there are no more
 * threads than cores, and a thread put to sleep takes 50 us and more to wake, against stages of
 * tens of us. After a while it yields, for more threads than cores. */
static void spin_pause(unsigned *k)
{
    if (++*k > 4096) {
        sched_yield();
        return;
    }
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
    __builtin_ia32_pause();
#endif
}

/* A frame's work before its bands, shared out among its threads: the primitives in chunks of
 * the stream, taken as they come, each chunk with its own counts and columns per band
 * (chunk_counts, chunk_cols); then each band's visits, in stream order: band b's of chunk c
 * begin where those of the chunks before it end. Whoever takes which chunk, the bins are the
 * same. */
typedef struct frame_job {
    engine_shared *sh;
    engine_thread *w;
    prim_share chunk;                 /* the fields every chunk shares (p0, p1, count: per chunk) */
    int64_t n_chunks, chunk_stride;
    /* chunk c's counts per band, then its columns per band (2 n_bands), at c chunk_stride: each
     * chunk's on cache lines of its own, which the threads write as they count */
    int64_t *chunk_mem;
    int64_t *bin_start, *bin, *band_cols;
    uint8_t *visit_own, *visit_drew;
    uint64_t *visit_raster;
    uint16_t *visit_events;
    int events, failed, live;
    int caller_core;                  /* the core the caller was on when it woke the helpers, or -1 */
    atomic_llong next_chunk[2];       /* of the counting pass and of the filling one */
    atomic_llong chunks_done[2];
    atomic_llong stage;               /* 1 counting, 2 filling, 3 drawing, -1 out of memory */
    atomic_int inside;                /* helpers drawing the frame */
} frame_job;

typedef struct frame_part {
    frame_job *job;
    int t;
} frame_part;

static void chunk_range(const frame_job *j, int64_t c, int64_t *p0, int64_t *p1)
{
    const int64_t n = j->sh->s->n_prims;
    *p0 = n * c / j->n_chunks;
    *p1 = n * (c + 1) / j->n_chunks;
}

static int64_t *chunk_counts(const frame_job *j, int64_t c)
{
    return j->chunk_mem + c * j->chunk_stride;
}

static int64_t *chunk_cols(const frame_job *j, int64_t c)
{
    return chunk_counts(j, c) + j->sh->n_bands;
}

static void chunk_count(frame_job *j, int64_t c)
{
    const int64_t nb = j->sh->n_bands;
    prim_share r = j->chunk;
    chunk_range(j, c, &r.p0, &r.p1);
    r.count = chunk_counts(j, c);
    memset(r.count, 0, (size_t)nb * sizeof *r.count);
    prim_share_run(&r);
    int64_t *cols = chunk_cols(j, c);
    for (int64_t b = 0; b < nb; b++) {
        cols[2 * b] = j->sh->d->width;
        cols[2 * b + 1] = 0;
    }
    for (int64_t p = r.p0; p < r.p1; p++) {
        const int64_t *pb = r.band + 5 * p;
        for (int64_t b = pb[0]; b <= pb[1]; b++) {
            if (pb[3] < cols[2 * b]) cols[2 * b] = pb[3];
            if (pb[4] > cols[2 * b + 1]) cols[2 * b + 1] = pb[4];
        }
    }
}

/* Between the two passes, on one thread: where each chunk's visits of each band begin, the
 * bands' columns, and the visit arrays. Returns -1 out of memory. */
static int frame_bins(frame_job *j)
{
    engine_shared *sh = j->sh;
    const int64_t nb = sh->n_bands, nc = j->n_chunks;
    int64_t nvis = 0;
    for (int64_t b = 0; b < nb; b++) {
        j->bin_start[b] = nvis;
        int64_t c0 = sh->d->width, c1 = 0;
        for (int64_t c = 0; c < nc; c++) {
            int64_t *count = chunk_counts(j, c) + b;
            const int64_t k = *count, *cols = chunk_cols(j, c) + 2 * b;
            *count = nvis; /* where chunk c's visits of band b begin */
            nvis += k;
            c0 = cols[0] < c0 ? cols[0] : c0;
            c1 = cols[1] > c1 ? cols[1] : c1;
        }
        j->band_cols[2 * b] = c0;
        j->band_cols[2 * b + 1] = c1;
    }
    j->bin_start[nb] = nvis;
    const size_t n = (size_t)(nvis > 0 ? nvis : 1);
    j->bin = malloc(n * sizeof *j->bin);
    j->visit_own = malloc(n * sizeof *j->visit_own);
    j->visit_raster = malloc(n * sizeof *j->visit_raster);
    j->visit_drew = malloc(n * sizeof *j->visit_drew);
    j->visit_events = j->events ? malloc(n * sizeof *j->visit_events) : NULL;
    if (!j->bin || !j->visit_own || !j->visit_raster || !j->visit_drew || (j->events && !j->visit_events)) return -1;
    sh->bin_start = j->bin_start;
    sh->band_cols = j->band_cols;
    sh->bin = j->bin;
    sh->visit_own = j->visit_own;
    sh->visit_raster = j->visit_raster;
    sh->visit_drew = j->visit_drew;
    sh->visit_events = j->visit_events;
    return 0;
}

static void chunk_fill(frame_job *j, int64_t c)
{
    const int64_t *pband = j->chunk.band;
    int64_t *at = chunk_counts(j, c), p0, p1;
    chunk_range(j, c, &p0, &p1);
    for (int64_t p = p0; p < p1; p++) {
        const int64_t *pb = pband + 5 * p;
        for (int64_t b = pb[0]; b <= pb[1]; b++) {
            const int64_t k = at[b]++;
            j->visit_own[k] = b == pb[2];
            j->bin[k] = p;
        }
    }
}

static void engine_thread_run(engine_thread *w);

/* Thread t of a frame: the counting pass, the bins (the caller's thread), the filling pass, the
 * bands. Each pass is taken in chunks as they come, and a thread that comes late (a helper takes
 * 50 us and more to wake) finds the chunks of a pass it missed all taken and goes on: no thread
 * waits for another but for the chunks it has taken. */
static void wait_for(atomic_llong *v, int64_t at_least)
{
    for (unsigned k = 0; atomic_load_explicit(v, memory_order_acquire) < at_least;) spin_pause(&k);
}

static void frame_thread_run(const frame_part *fp)
{
    frame_job *j = fp->job;
    const int64_t nc = j->n_chunks;
    for (int64_t c; (c = (int64_t)atomic_fetch_add(&j->next_chunk[0], 1)) < nc;) {
        chunk_count(j, c);
        atomic_fetch_add_explicit(&j->chunks_done[0], 1, memory_order_release);
    }
    if (fp->t == 0) {
        wait_for(&j->chunks_done[0], nc);
        j->failed = frame_bins(j) != 0;
        atomic_store_explicit(&j->stage, j->failed ? -1 : 2, memory_order_release);
    }
    for (unsigned k = 0; atomic_load_explicit(&j->stage, memory_order_acquire) == 1;) spin_pause(&k);
    if (atomic_load_explicit(&j->stage, memory_order_acquire) < 0) return;
    for (int64_t c; (c = (int64_t)atomic_fetch_add(&j->next_chunk[1], 1)) < nc;) {
        chunk_fill(j, c);
        atomic_fetch_add_explicit(&j->chunks_done[1], 1, memory_order_release);
    }
    if (fp->t == 0) {
        wait_for(&j->chunks_done[1], nc);
        atomic_store_explicit(&j->stage, 3, memory_order_release);
    }
    for (unsigned k = 0; atomic_load_explicit(&j->stage, memory_order_acquire) == 2;) spin_pause(&k);
    engine_thread_run(&j->w[fp->t]);
}

/* The helper threads, kept from frame to frame: a frame's thread 0 is its caller and threads
 * 1 .. want are helpers woken for it. Made per frame, a thread started 50 us after it was made,
 * on its maker's core: with the caller drawing too, the two shared one core in four frames of
 * ten until the scheduler moved one (the teapot at 1920x1080 on two cores, 1.4x as slow). A woken
 * thread goes back to the core it left when that core is idle. One frame at a time has the
 * helpers; a frame that finds them taken, or that cannot have a thread, is drawn by those it
 * has, down to its caller alone: the frame is the same whoever draws what. A forked child has
 * none of its parent's threads and starts without helpers. */
static struct {
    pthread_mutex_t lock;             /* guards the fields below */
    pthread_cond_t wake;
    int n;                            /* helpers alive */
    int want;                         /* helpers 1 .. want draw the frame of generation gen */
    int busy;                         /* a frame has the helpers */
    uint64_t gen;
    frame_job *job;
    uint64_t made[SPANFX_MAX_THREADS]; /* helper t's first generation is the one after made[t] */
} pool = {PTHREAD_MUTEX_INITIALIZER, PTHREAD_COND_INITIALIZER, 0, 0, 0, 0, NULL, {0}};

static void pool_forked(void)
{
    pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
    pthread_cond_t wake = PTHREAD_COND_INITIALIZER;
    pool.lock = lock;
    pool.wake = wake;
    pool.n = pool.want = pool.busy = 0;
    pool.job = NULL;
}

static void pool_once(void)
{
    pthread_atfork(NULL, NULL, pool_forked);
}

/* A helper woken on its caller's core moves off it. The scheduler puts a woken thread on the
 * core it left when that core is idle, else often on its waker's: while another process kept
 * the other core busy, a helper that once landed on the caller's core stayed there frame after
 * frame, and two threads drew the teapot at 1920x1080 no faster than one. On another core the
 * helper has at least its share of that core. Leaving the caller's core out of its cores moves
 * it; its cores are then given back. On an idle machine the helper is never on the caller's
 * core, and this does nothing. */
static void leave_core(int core)
{
#if defined(__linux__)
    if (core < 0 || sched_getcpu() != core) return;
    const size_t c = (size_t)core;
    cpu_set_t all, other;
    if (c >= CPU_SETSIZE || sched_getaffinity(0, sizeof all, &all) != 0 || !CPU_ISSET(c, &all)) return;
    other = all;
    CPU_CLR(c, &other);
    if (CPU_COUNT(&other) > 0 && sched_setaffinity(0, sizeof other, &other) == 0) sched_setaffinity(0, sizeof all, &all);
#else
    (void)core;
#endif
}

static void *pool_helper(void *arg)
{
    const int t = (int)(intptr_t)arg;
    pthread_mutex_lock(&pool.lock);
    uint64_t seen = pool.made[t];
    for (;;) {
        while (pool.gen == seen) pthread_cond_wait(&pool.wake, &pool.lock);
        seen = pool.gen;
        frame_job *j = pool.job;
        if (!j || t > pool.want) continue; /* the frame is done, or is not this helper's */
        atomic_fetch_add_explicit(&j->inside, 1, memory_order_relaxed);
        pthread_mutex_unlock(&pool.lock);
        leave_core(j->caller_core);
        const frame_part part = {j, t};
        frame_thread_run(&part);
        atomic_fetch_sub_explicit(&j->inside, 1, memory_order_release); /* the last touch of the frame */
        pthread_mutex_lock(&pool.lock);
    }
    return NULL;
}

/* The frame on `nt` threads, the caller's the first */
static void frame_threads(frame_job *j, int nt)
{
    static pthread_once_t once = PTHREAD_ONCE_INIT;
    int want = 0;
    if (nt > 1) {
        pthread_once(&once, pool_once);
        pthread_mutex_lock(&pool.lock);
        if (!pool.busy) {
            pthread_attr_t attr;
            if (pool.n < nt - 1 && pthread_attr_init(&attr) == 0) {
                pthread_attr_setdetachstate(&attr, PTHREAD_CREATE_DETACHED);
                for (pthread_t tid; pool.n < nt - 1;) {
                    pool.made[pool.n + 1] = pool.gen;
                    if (pthread_create(&tid, &attr, pool_helper, (void *)(intptr_t)(pool.n + 1)) != 0) break;
                    pool.n++;
                }
                pthread_attr_destroy(&attr);
            }
            want = pool.n < nt - 1 ? pool.n : nt - 1;
            if (want > 0) {
                pool.busy = 1;
                pool.job = j;
                pool.want = want;
            }
        }
        j->live = 1 + want;
#if defined(__linux__)
        j->caller_core = sched_getcpu();
#else
        j->caller_core = -1;
#endif
        if (want > 0) {
            pool.gen++;
            pthread_cond_broadcast(&pool.wake);
        }
        pthread_mutex_unlock(&pool.lock);
    } else {
        j->live = 1;
    }
    const frame_part part = {j, 0};
    frame_thread_run(&part);
    if (want == 0) return;
    /* no helper enters the frame from here; those inside are drawing their last band */
    pthread_mutex_lock(&pool.lock);
    pool.job = NULL;
    pthread_mutex_unlock(&pool.lock);
    for (unsigned k = 0; atomic_load_explicit(&j->inside, memory_order_acquire) > 0;) spin_pause(&k);
    pthread_mutex_lock(&pool.lock);
    pool.busy = 0;
    pthread_mutex_unlock(&pool.lock);
}

/* Visit bi, primitive p on the rows of the current band: setup (counted here when the visit owns
 * it), the edge walk and its spans; then the visit's raster cycles, whether it drew, and its
 * events. */
static void draw_prim(raster_ctx *x, phong_ctx *ph, engine_thread *w, int64_t bi)
{
    const engine_shared *sh = w->sh;
    const int64_t p = sh->bin[bi];
    const int setup_own = sh->visit_own[bi];
    const spanfx_design *d = sh->d;
    const spanfx_stream *s = sh->s;
    int64_t phong_rows[SPANFX_POLY_MAX_VERTS * SPANFX_MAX_CHANNELS];
    int64_t depth_rows[SPANFX_POLY_MAX_VERTS * SPANFX_MAX_CHANNELS];
    event_snap before; /* the events of this visit are what changes from here */
    if (sh->visit_events) event_snapshot(&before, &w->own);
    const prim_rec *rec = sh->recs && sh->recs[p].kind ? &sh->recs[p] : NULL;
    const int64_t v = rec ? 0 : s->prim_offsets[p];
    const int nv = rec ? 3 : (int)(s->prim_offsets[p + 1] - v);
    const uint64_t spans_before = w->own.spans;
    const int mode = rec ? rec->mode : s->prim_shading[p];
    /* the block goes on gathering the runs of consecutive Phong primitives of one material; any
     * other primitive draws after those runs */
    const int32_t material = mode != SPANFX_SHADE_PHONG ? 0 : rec ? rec->material : s->prim_material[p];
    if (x->blk && x->blk->n && (mode != SPANFX_SHADE_PHONG || material != ph->material)) flush_block(x);
    spanfx_counters *cs = setup_own ? x->own : x->scratch;
    x->c = cs;
    x->prim = p;
    const int64_t *attr = NULL, *xv = rec ? rec->x : s->xq + v, *yv = rec ? rec->y : s->yq + v;
    const int64_t *flat = rec ? rec->attr : s->flat_q + p * 3;
    int nch = 0, zch = -1;
    if (mode == SPANFX_SHADE_PHONG && rec) {
        nch = ph->nch + (x->depth != NULL);
        zch = x->depth ? ph->nch : -1;
        attr = rec->attr;
    } else if (mode == SPANFX_SHADE_PHONG) {
        phong_attr(ph, s, v, nv, phong_rows);
        attr = phong_rows;
        nch = ph->nch;
        if (x->depth) {
            /* depth is one more channel, last */
            for (int k = 0; k < nv; k++) {
                for (int ch = 0; ch < nch; ch++) depth_rows[k * (nch + 1) + ch] = attr[k * nch + ch];
                depth_rows[k * (nch + 1) + nch] = s->zq[v + k];
            }
            zch = nch++;
            attr = depth_rows;
        }
    } else if (rec) {
        color_channels(mode, x->ncol, x->depth != NULL, &nch, &zch);
        attr = nch ? rec->attr : NULL;
    } else {
        attr = color_attr(s, p, v, nv, mode, x->ncol, x->depth != NULL, 0, depth_rows, &nch, &zch);
    }
    x->zch = zch;
    x->su = mode == SPANFX_SHADE_PHONG ? sh->su_normal : sh->su_color;
    x->reg = x->su->reg;
    x->pu = NULL;
    int64_t persp_rows[SPANFX_POLY_MAX_VERTS * SPANFX_MAX_CHANNELS];
    int premul = 0;
    const int64_t *attr_in = attr; /* the boundary codes, as the setup's input records show them */
    const int nch_in = nch;
    if (sh->pu_color && mode != SPANFX_SHADE_FLAT) {
        /* a q per channel on setup's multiplier, q itself as one more channel before z */
        const int na = zch >= 0 ? nch - 1 : nch, in = x->su->cf, f = x->reg.frac_bits, pf = d->persp_frac_bits;
        const int wp = nch + 1;
        for (int k = 0; k < nv; k++) {
            const int64_t q = s->invw_q[v + k];
            for (int ch = 0; ch < na; ch++)
                persp_rows[k * wp + ch] = fx_narrow(attr[k * nch + ch] * q, in + pf - f, x->reg, (fx_round)d->grad_round,
                                                   FX_SAT, &cs->sat[SPANFX_UNIT_SETUP]);
            persp_rows[k * wp + na] = q * (INT64_C(1) << (f - pf));
            if (zch >= 0) persp_rows[k * wp + na + 1] = attr[k * nch + zch];
        }
        x->na = na;
        if (zch >= 0) zch = na + 1;
        x->zch = zch;
        nch = wp;
        attr = persp_rows;
        premul = na * nv;
        x->su = mode == SPANFX_SHADE_PHONG ? sh->su_pnormal : sh->su_pcolor;
        x->pu = mode == SPANFX_SHADE_PHONG ? sh->pu_normal : sh->pu_color;
    }
    x->ph = NULL;
    x->one_pass = !x->tr && !x->pu && x->depth && mode != SPANFX_SHADE_PHONG;
    if (mode == SPANFX_SHADE_PHONG) {
        const int32_t m = material;
        ph->mat = &sh->mats[m];
        ph->pw = &ph->power[m];
        ph->material = m;
        ph->ii_power = ph->mat->has_specular ? spanfx_power_cycles(ph->pw, d->power_pipelined) : 0;
        ph->ii = ph->ii_vectors > ph->ii_power ? ph->ii_vectors : ph->ii_power;
        if (ph->ii < 1) ph->ii = 1;
        x->ph = ph;
    }
    x->phong_rows = x->ph && x->blk && !x->tr && !x->pu;
    x->lim = mode == SPANFX_SHADE_PHONG ? x->lim_normal : x->lim_color;
    x->fit = 0;
    uint64_t setup = 0, raster = 0;
    if (nv > 3) {
        if (x->tr) trace_setup_in(x->tr, s, p, attr_in, nch_in, x->ncol, x->pu != NULL);
        raster = polygon(x, xv, yv, nv, attr, nch, zch, flat, (int32_t)p, &setup);
        setup += (uint64_t)premul;
        SPANFX_COUNT(cs->busy[SPANFX_UNIT_SETUP], setup);
    } else {
        spanfx_setup_out o;
        int ok = spanfx_setup_triangle(x->su, xv, yv, attr, nch, zch, flat, &o, cs);
        if (!ok) o.nch = 0;
        if (x->tr) trace_setup(x->tr, s, p, attr_in, nch_in, x->ncol, x->pu != NULL, ok, &o);
        /* The reciprocal and gradient products run only for interpolated triangles with an area. */
        setup = spanfx_cycles_setup(d, &x->su->recip, attr && ok ? nch : 0) + (uint64_t)premul;
        SPANFX_COUNT(cs->busy[SPANFX_UNIT_SETUP], setup);
        if (!ok) {
            SPANFX_COUNT(cs->prims_degenerate, 1);
        } else {
            const spanfx_edge *L0, *R0, *L1, *R1;
            if (o.long_is_left) {
                L0 = L1 = &o.edge[0];
                R0 = &o.edge[1];
                R1 = &o.edge[2];
            } else {
                R0 = R1 = &o.edge[0];
                L0 = &o.edge[1];
                L1 = &o.edge[2];
            }
            spanfx_walk_edge lw = {NULL, 0, 0}, rw = {NULL, 0, 0};
            /* not cleared (29 words a visit): the first segment with rows loads it, lw.e NULL until then */
            int64_t cl[SPANFX_MAX_CHANNELS];
            raster = segment(x, &o, L0, R0, o.row_top, o.row_mid, 1, &lw, &rw, cl, (int32_t)p);
            raster += segment(x, &o, L1, R1, o.row_mid, o.row_end, 0, &lw, &rw, cl, (int32_t)p);
        }
    }
    if (sh->visit_events) flush_block(x); /* the visit's events are read next */
    if (setup_own) sh->setup_cycles[p] = setup;
    sh->visit_raster[bi] = raster;
    sh->visit_drew[bi] = w->own.spans > spans_before;
    if (sh->visit_events) sh->visit_events[bi] = events_since(&before, &w->own);
}

/* A band's rows from the thread's buffers to the frame. The frame is written once and read by
 * nothing here, so, where the processor has them, with streaming stores, which do not fetch the
 * frame's old lines into the cache as plain stores do (the teapot's frame at 1920x1080 and
 * 1280x720 drew 1.1x and 1.06x as fast as with memcpy, on a Zen 3 processor): the head up to a
 * cache line's boundary and the tail with memcpy, the whole lines between. */
static void band_copy_out(void *dst, const void *src, size_t bytes)
{
    char *d = dst;
    const char *s = src;
#if defined(__SSE2__)
    const size_t to_line = (size_t)(-(uintptr_t)d & (CACHE_LINE - 1)), head = to_line < bytes ? to_line : bytes;
    memcpy(d, s, head);
    d += head;
    s += head;
    bytes -= head;
    for (; bytes >= CACHE_LINE; bytes -= CACHE_LINE, d += CACHE_LINE, s += CACHE_LINE)
        for (int k = 0; k < CACHE_LINE; k += 16)
            _mm_stream_si128((__m128i *)(void *)(d + k), _mm_loadu_si128((const __m128i *)(const void *)(s + k)));
#endif
    memcpy(d, s, bytes);
}

/* bytes of the frame set to the byte c, with band_copy_out's streaming stores */
static void band_fill_out(void *dst, int c, size_t bytes)
{
    char *d = dst;
#if defined(__SSE2__)
    const size_t to_line = (size_t)(-(uintptr_t)d & (CACHE_LINE - 1)), head = to_line < bytes ? to_line : bytes;
    memset(d, c, head);
    d += head;
    bytes -= head;
    const __m128i v = _mm_set1_epi8((char)c);
    for (; bytes >= CACHE_LINE; bytes -= CACHE_LINE, d += CACHE_LINE)
        for (int k = 0; k < CACHE_LINE; k += 16) _mm_stream_si128((__m128i *)(void *)(d + k), v);
#endif
    memset(d, c, bytes);
}

/* A band's rows of the thread's buffers to the frame: columns [c0, c1) copied, the rest (where
 * none of the band's primitives reaches) the clear colour 0 and id -1, which the buffers there
 * were not given */
static void band_out(const engine_shared *sh, const raster_ctx *x, int64_t c0, int64_t c1)
{
    const int64_t W = sh->d->width, rows = x->y1 - x->y0;
    uint16_t *rgb = sh->rgb + x->y0 * W * 3;
    int32_t *ids = sh->prim_id + x->y0 * W;
    const size_t px = sizeof *rgb * 3, pi = sizeof *ids;
    if (c1 <= c0) {
        band_fill_out(rgb, 0, (size_t)(rows * W) * px);
        band_fill_out(ids, 0xff, (size_t)(rows * W) * pi);
    } else if (c0 == 0 && c1 == W) {
        band_copy_out(rgb, x->rgb, (size_t)(rows * W) * px);
        band_copy_out(ids, x->prim_id, (size_t)(rows * W) * pi);
    } else {
        for (int64_t r = 0; r < rows; r++) {
            uint16_t *fr = rgb + r * W * 3;
            const uint16_t *br = x->rgb + r * W * 3;
            band_fill_out(fr, 0, (size_t)c0 * px);
            band_copy_out(fr + c0 * 3, br + c0 * 3, (size_t)(c1 - c0) * px);
            band_fill_out(fr + c1 * 3, 0, (size_t)(W - c1) * px);
            int32_t *fi = ids + r * W;
            const int32_t *bi = x->prim_id + r * W;
            band_fill_out(fi, 0xff, (size_t)c0 * pi);
            band_copy_out(fi + c0, bi + c0, (size_t)(c1 - c0) * pi);
            band_fill_out(fi + c1, 0xff, (size_t)(W - c1) * pi);
        }
    }
}

static void engine_thread_run(engine_thread *w)
{
    const engine_shared *sh = w->sh;
    const spanfx_design *d = sh->d;
    const int64_t W = d->width, H = d->height;
    memset(&w->own, 0, sizeof w->own);
    raster_ctx x;
    x.d = d;
    x.span_kernel = spanfx_engine_span_kernel();
    x.rgb = w->band_rgb ? w->band_rgb : sh->rgb;
    x.prim_id = w->band_rgb ? w->band_ids : sh->prim_id;
    x.row0 = 0;
    x.own = &w->own;
    x.scratch = &w->scratch;
    x.c = x.own;
    x.ph = NULL;
    x.tr = sh->tr;
    x.norm_in = x.norm_out = NULL;
    x.ncol = sh->pr->color_channels;
    x.depth = sh->depth ? &w->depth : NULL;
    spanfx_quant_init(&x.q, d->dda_frac_bits, d->out_bits, (fx_round)d->out_round);
    fit_limits lim_color, lim_normal;
    fit_limits_init(&lim_color, &x, sh->su_color->reg);
    fit_limits_init(&lim_normal, &x, sh->su_normal->reg);
    x.lim_color = &lim_color;
    x.lim_normal = &lim_normal;
    x.lim = &lim_color;
    phong_ctx ph;
    x.blk = NULL;
    if (sh->ph) {
        ph = *sh->ph;
        x.blk = malloc(sizeof *x.blk); /* without it, span by span: the same frame, more slowly */
        if (x.blk) x.blk->n = x.blk->nseg = 0;
    }
    /* the bands in the order the threads come for them: whichever thread draws a band, its
     * counts are the same, and they are summed */
    for (int64_t band; (band = (int64_t)atomic_fetch_add(sh->next_band, 1)) < sh->n_bands;) {
        x.y0 = band * sh->band_rows;
        x.y1 = x.y0 + sh->band_rows < H ? x.y0 + sh->band_rows : H;
        if (w->band_rgb) x.row0 = x.y0;
        /* In the thread's own buffers, only the columns the band's primitives may draw are
         * cleared, and copied out (band_out): a band of a mesh is mostly background, and clearing
         * and copying whole rows were a tenth of the bunny's frame at 3840x2160. Nothing reads
         * the buffers' other columns but the depth block writes, which put back what they read. */
        const int cols = w->band_rgb != NULL;
        const int64_t c0 = cols ? sh->band_cols[2 * band] : 0, c1 = cols ? sh->band_cols[2 * band + 1] : W;
        if (cols) {
            for (int64_t j = x.y0; j < x.y1 && c0 < c1; j++) {
                memset(rgb_at(&x, j, c0), 0, (size_t)(c1 - c0) * 3 * sizeof *x.rgb);
                memset(id_at(&x, j, c0), 0xff, (size_t)(c1 - c0) * sizeof *x.prim_id);
            }
        } else {
            const size_t npix = (size_t)((x.y1 - x.y0) * W);
            memset(rgb_at(&x, x.y0, 0), 0, npix * 3 * sizeof *x.rgb);
            memset(id_at(&x, x.y0, 0), 0xff, npix * sizeof *x.prim_id); /* -1, every byte set */
        }
        if (x.depth) {
            w->depth.row0 = x.y0;
            spanfx_depth_clear_cols(x.depth, x.y0, x.y1, c0, c1); /* nothing where c1 <= c0 */
        }
        const int64_t bend = sh->bin_start[band + 1];
        for (int64_t bi = sh->bin_start[band]; bi < bend; bi++) {
#if defined(__GNUC__) || defined(__clang__)
            /* the record of the visit a few ahead, while this one is drawn (a hint: nothing
             * computed depends on it) */
            if (sh->recs && bi + 6 < bend) {
                const char *r = (const char *)&sh->recs[sh->bin[bi + 6]];
                __builtin_prefetch(r);
                __builtin_prefetch(r + 64);
                __builtin_prefetch(r + sizeof(prim_rec) - 1);
            }
#endif
            draw_prim(&x, &ph, w, bi);
        }
        flush_block(&x);
        if (w->band_rgb) band_out(sh, &x, c0, c1);
    }
#if defined(__SSE2__)
    _mm_sfence(); /* the streaming stores of band_copy_out reach the frame before the thread ends */
#endif
    free(x.blk);
}

int spanfx_engine_run(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                      spanfx_counters *c, spanfx_trace *tr, uint16_t *prim_events, char *err, size_t errlen)
{
    return spanfx_engine_run_threads(d, s, rgb, prim_id, c, tr, prim_events, 1, err, errlen);
}

int spanfx_engine_run_threads(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                              spanfx_counters *c, spanfx_trace *tr, uint16_t *prim_events, int threads, char *err,
                              size_t errlen)
{
    memset(c, 0, sizeof *c);
    if (threads < 1 || threads > SPANFX_MAX_THREADS) {
        snprintf(err, errlen, "engine: threads = %d; expected 1 to %d", threads, SPANFX_MAX_THREADS);
        return -1;
    }
    if (spanfx_design_check(d, err, errlen) != 0) return -1;
    if (spanfx_stream_check(d, s, err, errlen) != 0) return -1;
    spanfx_presence pr;
    spanfx_chip_presence(d, s, &pr);
    if (spanfx_stream_check_depth(d, s, &pr, err, errlen) != 0) return -1;
    /* a trace is one ordered record of the frame: drawn on one thread */
    const int nt = tr ? 1 : threads;
    const int64_t np = s->n_prims > 0 ? s->n_prims : 1;

    spanfx_setup_unit su_color, su_normal;
    spanfx_setup_init(&su_color, d, fx_sq(d->dda_int_bits, d->dda_frac_bits), d->color_frac_bits);
    spanfx_setup_init(&su_normal, d, fx_sq(d->normal_dda_int_bits, d->normal_dda_frac_bits), d->normal_frac_bits);
    spanfx_setup_unit su_pcolor = su_color, su_pnormal = su_normal;
    su_pcolor.cf = su_color.reg.frac_bits;
    su_pnormal.cf = su_normal.reg.frac_bits;
    spanfx_persp_unit pu_color, pu_normal;
    spanfx_persp_init(&pu_color, d, su_color.reg);
    spanfx_persp_init(&pu_normal, d, su_normal.reg);
    if (tr) trace_frame(tr, s);

    int any_phong = 0;
    for (int64_t p = 0; p < s->n_prims; p++) any_phong |= s->prim_shading[p] == SPANFX_SHADE_PHONG;
    phong_ctx ph;
    spanfx_material_regs *mats = NULL;
    ph.power = NULL;
    uint64_t *setup_cycles = calloc((size_t)np, sizeof *setup_cycles);
    int64_t *pband = NULL;
    uint8_t *drew_p = NULL;
    uint64_t *raster_p = NULL;
    prim_rec *recs = NULL;
    engine_thread *w = calloc((size_t)nt, sizeof *w);
    /* the frame's bins and visits, which its threads make and done: frees */
    frame_job job;
    memset(&job, 0, sizeof job);
    int rc = -1;
    if (!setup_cycles || !w) {
        snprintf(err, errlen, "engine: out of memory for %lld primitives", (long long)s->n_prims);
        goto done;
    }
    if (any_phong && phong_begin(&ph, d, s, pr.color_channels, &mats) != 0) {
        snprintf(err, errlen, "engine: out of memory for %lld materials", (long long)s->n_materials);
        goto done;
    }
    engine_shared sh;
    memset(&sh, 0, sizeof sh);
    sh.d = d;
    sh.s = s;
    sh.rgb = rgb;
    sh.prim_id = prim_id;
    sh.tr = tr;
    sh.pr = &pr;
    sh.su_color = &su_color;
    sh.su_normal = &su_normal;
    sh.ph = any_phong ? &ph : NULL;
    sh.mats = mats;
    sh.depth = pr.depth;
    sh.setup_cycles = setup_cycles;
    sh.nt = nt;
    if (pr.persp) {
        sh.su_pcolor = &su_pcolor;
        sh.su_pnormal = &su_pnormal;
        sh.pu_color = &pu_color;
        sh.pu_normal = &pu_normal;
    }
    sh.band_rows = tr ? (d->height > 0 ? d->height : 1) : band_rows(d, any_phong);
    /* a thread's band memory: colour codes and ids when the band is not the frame, z with the
     * depth unit, each part on a cache line's boundary */
    const size_t band_px = (size_t)(sh.band_rows * d->width);
    const size_t rgb_bytes = sh.band_rows < d->height ? cache_lines(band_px * 3 * sizeof(uint16_t)) : 0;
    const size_t ids_bytes = rgb_bytes ? cache_lines(band_px * sizeof(int32_t)) : 0;
    const size_t z_bytes = pr.depth ? band_px * sizeof(int32_t) : 0;
    for (int t = 0; t < nt; t++) {
        w[t].sh = &sh;
        w[t].mem = mem_take(rgb_bytes + ids_bytes + z_bytes, &w[t].mem_bytes);
        if (!w[t].mem) {
            snprintf(err, errlen, "engine: out of memory for a %dx%lld band", d->width, (long long)sh.band_rows);
            goto done;
        }
        char *m = w[t].mem;
        if (rgb_bytes) {
            w[t].band_rgb = (uint16_t *)(void *)m;
            w[t].band_ids = (int32_t *)(void *)(m + rgb_bytes);
        }
        if (pr.depth) spanfx_depth_on(&w[t].depth, d, (int32_t *)(void *)(m + rgb_bytes + ids_bytes));
    }
    if (prim_events) memset(prim_events, 0, (size_t)s->n_prims * sizeof *prim_events);
    /* each band's primitives, by a counting sort on the bands each may reach (frame_job): the
     * visits of a band stay in stream order */
    sh.n_bands = (d->height + sh.band_rows - 1) / sh.band_rows;
    job.sh = &sh;
    job.w = w;
    job.events = prim_events != NULL;
    job.n_chunks = nt == 1 || s->n_prims < 1 ? 1 : s->n_prims < 8 * nt ? s->n_prims : 8 * nt;
    job.bin_start = calloc((size_t)sh.n_bands + 1, sizeof *job.bin_start);
    pband = malloc((size_t)np * 5 * sizeof *pband);
    job.band_cols = malloc((size_t)sh.n_bands * 2 * sizeof *job.band_cols);
    job.chunk_stride = (3 * sh.n_bands + 7) / 8 * 8;
    job.chunk_mem = aligned_alloc(CACHE_LINE, (size_t)(job.n_chunks * job.chunk_stride) * sizeof *job.chunk_mem);
    recs = !tr && !pr.persp ? malloc((size_t)np * sizeof *recs) : NULL;
    raster_p = calloc((size_t)np, sizeof *raster_p);
    drew_p = calloc((size_t)np, sizeof *drew_p);
    if (!job.bin_start || !pband || !job.band_cols || !job.chunk_mem || (!tr && !pr.persp && !recs) || !raster_p || !drew_p) {
        snprintf(err, errlen, "engine: out of memory for %lld primitives", (long long)s->n_prims);
        goto done;
    }
    job.chunk = (prim_share){recs, d, s, 0, 0, sh.band_rows, pband, NULL, pr.color_channels, pr.depth,
                             sh.ph ? sh.ph->nch : 0};
    sh.recs = recs;
    atomic_llong next_band;
    atomic_init(&next_band, 0);
    sh.next_band = &next_band;
    atomic_init(&job.next_chunk[0], 0);
    atomic_init(&job.next_chunk[1], 0);
    atomic_init(&job.chunks_done[0], 0);
    atomic_init(&job.chunks_done[1], 0);
    atomic_init(&job.stage, 1);
    atomic_init(&job.inside, 0);
    frame_threads(&job, nt);
    if (job.failed) {
        snprintf(err, errlen, "engine: out of memory for %lld primitives", (long long)s->n_prims);
        goto done;
    }

    /* Every count was made once, by the thread owning it: the frame's are their sums. The
     * cycles compose in stream order, each primitive's raster cycles summed over the threads. */
    uint64_t *sum = (uint64_t *)c;
    for (int t = 0; t < job.live; t++) {
        const uint64_t *part = (const uint64_t *)&w[t].own;
        for (size_t k = 0; k < sizeof *c / sizeof *sum; k++) sum[k] += part[k];
    }
    c->prims_in = (uint64_t)s->n_prims;
    c->prims_drawn = 0;
    for (int64_t bi = 0; bi < job.bin_start[sh.n_bands]; bi++) {
        const int64_t p = job.bin[bi];
        raster_p[p] += job.visit_raster[bi];
        drew_p[p] |= job.visit_drew[bi];
        if (prim_events) prim_events[p] |= job.visit_events[bi];
    }
    spanfx_cycle_acc acc;
    spanfx_cycles_begin(&acc, d);
    for (int64_t p = 0; p < s->n_prims; p++) {
        SPANFX_COUNT(c->prims_drawn, (uint64_t)drew_p[p]);
        spanfx_cycles_add(&acc, setup_cycles[p], raster_p[p]);
    }
    c->cycles_total = spanfx_cycles_end(&acc, spanfx_pipeline_fill(d, &pr));
    rc = 0;
done:
    if (w)
        for (int t = 0; t < nt; t++) mem_give(w[t].mem, w[t].mem_bytes);
    free(w);
    free(setup_cycles);
    free(job.bin_start);
    free(job.bin);
    free(pband);
    free(job.band_cols);
    free(job.chunk_mem);
    free(job.visit_own);
    free(job.visit_raster);
    free(job.visit_drew);
    free(job.visit_events);
    free(raster_p);
    free(drew_p);
    free(recs);
    free(ph.power);
    free(mats);
    return rc;
}
