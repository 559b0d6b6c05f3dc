/* engine.h: the span engine: setup -> edge walk -> span DDA -> output quantiser -> framebuffer.
 *
 * Consumes the code side of the engine input stream (docs/stream.md) in stream order; a later
 * primitive overwrites an earlier one where both cover a pixel (no depth unit in this design).
 * Flat primitives load their colour into the accumulators with zero gradients and skip the
 * reciprocal and gradient products. Phong primitives interpolate the vertex normal, then
 * normalise (normalise.h) and shade (shader.h, power.h) every pixel; the per-pixel units work
 * in a pipeline whose slowest unit sets the pixel rate (cycles.h). Reentrant: every register lives in this call's frame.
 */
#ifndef SPANFX_ENGINE_H
#define SPANFX_ENGINE_H

#include <stddef.h>
#include <stdint.h>

#include "counters.h"
#include "design.h"
#include "trace.h"

enum { SPANFX_SHADE_FLAT = 0, SPANFX_SHADE_GOURAUD = 1, SPANFX_SHADE_PHONG = 2 };

typedef struct spanfx_stream {
    int64_t n_prims;
    int64_t n_verts;
    const int64_t *prim_offsets;  /* n_prims + 1, vertex range of each primitive */
    const uint8_t *prim_shading;  /* n_prims, SPANFX_SHADE_* */
    const int64_t *xq;            /* n_verts, sQ(coord_int_bits).(subpixel_bits) */
    const int64_t *yq;            /* n_verts */
    const int64_t *color_q;       /* n_verts x 3, uQ(color_int_bits).(color_frac_bits) */
    const int64_t *flat_q;        /* n_prims x 3, same format */
    /* Phong: per-vertex normals, per-primitive materials, per-frame lights */
    const int64_t *normal_q;      /* n_verts x 3, sQ1.(normal_frac_bits) */
    const int32_t *prim_material; /* n_prims, index into the material table */
    int64_t n_materials;
    int64_t n_lights;             /* 0..SPANFX_MAX_LIGHTS (shader.h) */
    const int64_t *mat_ambient_q; /* n_materials x 3, colour format: ka x ambient light */
    const int64_t *mat_diffuse_q; /* n_materials x n_lights x 3: kd x light colour x intensity */
    const int64_t *mat_specular_q;/* n_materials x n_lights x 3: ks x light colour x intensity */
    const int32_t *mat_shininess; /* n_materials, 1..2048 */
    const int64_t *light_q;       /* n_lights x 3, unit vector toward the light, eye space, sQ1.(unit_frac_bits) */
    const int64_t *half_q;        /* n_lights x 3, unit half vector normalize(L + (0, 0, 1)) */
    const uint8_t *light_interp;  /* n_lights: 1 when L and H vary (point light or local viewer) */
    const int64_t *vlight_q;      /* n_verts x n_lights x 3, per-vertex unit L, sQ1.(normal_frac_bits) */
    const int64_t *vhalf_q;       /* n_verts x n_lights x 3, per-vertex unit H, same format */
    const int64_t *zq;            /* n_verts, window depth uQ0.(depth_bits); read by the depth unit (may be NULL without one) */
    const int64_t *invw_q;        /* n_verts, 1/w normalised per primitive, uQ1.(persp_frac_bits) in [1, 2^pf]; read
                                   * under interp = perspective (may be NULL otherwise) */
} spanfx_stream;

/* Pipeline fill cycles of the chip the stream needs (presence.h, cycles.h). */
struct spanfx_presence;
uint64_t spanfx_pipeline_fill(const spanfx_design *d, const struct spanfx_presence *p);

/* 1 when the polygon of n vertex codes (x, y) is convex as the polygon walker needs it: every
 * turn between edges the same way (collinear vertices and repeated ones allowed, a line folding
 * back on itself not) and one loop around in y. The host decides
 * with this, on the codes it sends, which kept polygons to triangulate (pyharness/stream.py). */
int spanfx_polygon_convex(const int64_t *x, const int64_t *y, int n);

/* Checks the stream against the design's formats. 0, or -1 with a message naming the
 * primitive or vertex, the array and the allowed range. Depth codes are checked by
 * spanfx_stream_check_depth, once the chip is known to have a depth unit. */
int spanfx_stream_check(const spanfx_design *d, const spanfx_stream *s, char *err, size_t errlen);

/* With a depth unit present (p->depth): depth codes within uQ0.depth_bits and depth_bits within
 * the accumulators that carry z. 0, or -1 with a message. */
int spanfx_stream_check_depth(const spanfx_design *d, const spanfx_stream *s, const struct spanfx_presence *p,
                              char *err, size_t errlen);

/* Per-primitive events (spanfx_engine_run's prim_events): bit u (a spanfx_unit) is set when unit u
 * saturated or wrapped a value while drawing the primitive, SPANFX_EV_DEGENERATE when the
 * normaliser met N.N below one LSB on one of its pixels. They tie an error to the primitive that
 * caused it: the harness's no-silent-error check (pyharness/bounds.py) excuses a pixel above the
 * design's bound only by an event of its own primitive. */
enum { SPANFX_EV_DEGENERATE = 1 << SPANFX_UNIT_COUNT };

/* Renders the stream. rgb: width x height x 3 codes, row-major from the top row; prim_id:
 * width x height, the primitive that wrote each pixel or -1. Both caller-owned, overwritten.
 * c is zeroed and filled. tr: NULL, or a trace (caller-owned, initialised) that receives every
 * unit-boundary record (trace.h). prim_events: NULL, or n_prims masks (caller-owned,
 * overwritten) of the events of each primitive (above). Returns 0, or -1 with a message in err
 * for a bad design or stream (nothing is drawn then). */
int spanfx_engine_run(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                      spanfx_counters *c, spanfx_trace *tr, uint16_t *prim_events, char *err, size_t errlen);

/* spanfx_engine_run on `threads` threads (1 to SPANFX_MAX_THREADS), each taking bands of rows
 * (engine.c) as it comes for them: the same frame, primitive ids, events and counters as one
 * thread, bit for bit (every count is made once, in the band owning its row or, for a
 * primitive's setup, the band of its first row; the cycles compose in stream order after the
 * threads are done). The calling thread is one of them; the others are helper threads kept
 * from frame to frame (one frame at a time has them: a frame drawn while another has them is
 * drawn by its caller alone). A trace is drawn on one thread whatever `threads` says. */
#define SPANFX_MAX_THREADS 64
int spanfx_engine_run_threads(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                              spanfx_counters *c, spanfx_trace *tr, uint16_t *prim_events, int threads, char *err,
                              size_t errlen);

/* spanfx_span_kernel (spanfx.h): 2 span512.h, 1 span256.h, 0 the scalar row loop */
int spanfx_engine_span_kernel(void);

#endif
