/* stream_util.h: small triangle streams for the C tests. */
#ifndef SPANFX_STREAM_UTIL_H
#define SPANFX_STREAM_UTIL_H

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../../csrc/spanfx.h"
#include "../../rtl_model/normalise.h"

#define TS_MAX 4096

typedef struct test_stream {
    int64_t n;
    int64_t offsets[TS_MAX + 1];
    uint8_t shading[TS_MAX];
    int64_t xq[TS_MAX * 3], yq[TS_MAX * 3];
    int64_t color_q[TS_MAX * 9], flat_q[TS_MAX * 3];
    double color[TS_MAX * 9], flat[TS_MAX * 3];
} test_stream;

static inline void ts_clear(test_stream *t) { t->n = 0; t->offsets[0] = 0; }

/* Adds a triangle with positions in subpixel codes and per-vertex float colours (quantised
 * to the design's colour format by truncation, which the tests do not depend on). */
static inline void ts_add(test_stream *t, const spanfx_design *d, const int64_t x[3], const int64_t y[3],
                          const double col[9], int gouraud)
{
    int64_t p = t->n++;
    t->offsets[p + 1] = t->offsets[p] + 3;
    t->shading[p] = (uint8_t)(gouraud ? SPANFX_SHADE_GOURAUD : SPANFX_SHADE_FLAT);
    double scale = (double)(INT64_C(1) << d->color_frac_bits);
    for (int k = 0; k < 3; k++) {
        t->xq[p * 3 + k] = x[k];
        t->yq[p * 3 + k] = y[k];
        for (int c = 0; c < 3; c++) {
            t->color[(p * 3 + k) * 3 + c] = col[k * 3 + c];
            t->color_q[(p * 3 + k) * 3 + c] = (int64_t)(col[k * 3 + c] * scale);
        }
    }
    for (int c = 0; c < 3; c++) {
        t->flat[p * 3 + c] = col[c];
        t->flat_q[p * 3 + c] = (int64_t)(col[c] * scale);
    }
}

static inline spanfx_stream ts_view(const test_stream *t)
{
    spanfx_stream s;
    s.n_prims = t->n;
    s.n_verts = t->offsets[t->n];
    s.prim_offsets = t->offsets;
    s.prim_shading = t->shading;
    s.xq = t->xq;
    s.yq = t->yq;
    s.color_q = t->color_q;
    s.flat_q = t->flat_q;
    s.normal_q = NULL;
    s.prim_material = NULL;
    s.n_materials = 0;
    s.n_lights = 0;
    s.mat_ambient_q = s.mat_diffuse_q = s.mat_specular_q = NULL;
    s.mat_shininess = NULL;
    s.light_q = s.half_q = NULL;
    s.light_interp = NULL;
    s.vlight_q = s.vhalf_q = NULL;
    s.zq = NULL;
    return s;
}

static inline spanfx_stream_float ts_float(const test_stream *t)
{
    spanfx_stream_float f;
    memset(&f, 0, sizeof f);
    f.color = t->color;
    f.flat = t->flat;
    return f;
}

#endif
