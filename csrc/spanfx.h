/* spanfx.h: the public API of the spanfx library, the ABI the Python harness loads.
 *
 * Conventions: caller-owned state first; every array is caller-owned and must hold the number
 * of elements stated; functions return 0 on success and -1 on error with a message naming the
 * problem written to err (errlen bytes, always NUL-terminated). Nothing is global: calls may
 * run concurrently on different data.
 */
#ifndef SPANFX_H
#define SPANFX_H

#include <stddef.h>
#include <stdint.h>

#include "../rtl_model/counters.h"
#include "../rtl_model/design.h"
#include "../rtl_model/engine.h"

#define SPANFX_VERSION "0.1.0"

const char *spanfx_version(void);

/* Design point: size of the struct (the harness allocates it opaquely), defaults, fields. */
size_t spanfx_design_size(void);
void spanfx_design_default(spanfx_design *d);
int spanfx_design_field_count(void);
/* Describes field i; the strings are static. kind: spanfx_field_kind. choices may be NULL. */
int spanfx_design_field_info(int i, const char **name, int *kind, double *min, double *max,
                             const char **choices, const char **doc);
/* Sets a field by name (enums by index, bools 0/1, auto fields 0 for auto); checks type and range of that field. */
int spanfx_design_set(spanfx_design *d, const char *name, double value, char *err, size_t errlen);
int spanfx_design_get(const spanfx_design *d, const char *name, double *value, char *err, size_t errlen);
int spanfx_design_validate(const spanfx_design *d, char *err, size_t errlen);
/* spanfx_coord_int_bits(d), the position bits with "auto" resolved, is declared in design.h. */

size_t spanfx_counters_size(void);
int spanfx_unit_count(void);
/* spanfx_unit_name(int) is declared in counters.h. */

/* Host side of the engine boundary: float values to codes of one boundary format, with the
 * design's rounding. format: SPANFX_FMT_POSITION (sQ(coord_int_bits).(subpixel_bits), pos_round;
 * a value outside the format is an error), SPANFX_FMT_COLOR (uQ(color_int_bits).(color_frac_bits),
 * color_round, saturating), SPANFX_FMT_NORMAL (sQ1.(normal_frac_bits), color_round, saturating),
 * SPANFX_FMT_UNIT (sQ1.(unit_frac_bits), color_round, saturating), SPANFX_FMT_DEPTH (uQ0.(depth_bits),
 * round half even, saturating), SPANFX_FMT_INVW (a vertex's 1/w over its primitive's largest,
 * uQ1.(persp_frac_bits) codes 1 to 2^persp_frac_bits, round half even, saturating). NaN or infinity is an error
 * naming `what` and the index (row and column for `cols` > 1). Saturations are added to *sat. */
enum { SPANFX_FMT_POSITION = 0, SPANFX_FMT_COLOR = 1, SPANFX_FMT_NORMAL = 2, SPANFX_FMT_UNIT = 3, SPANFX_FMT_DEPTH = 4,
       SPANFX_FMT_INVW = 5 };
int spanfx_quantize(const spanfx_design *d, int format, int64_t n, int cols, const double *in, int64_t *out,
                    uint64_t *sat, const char *what, char *err, size_t errlen);
/* The format and rounding spanfx_quantize takes for `format` under design d: out = {signed,
 * int_bits, frac_bits, rounding}. Its codes are a function of these and the values alone, so a
 * host may keep them for every design that gives the same four (pyharness FrameCache). -1 (err
 * set) where spanfx_quantize would refuse the design or the format. */
int spanfx_quantize_format(const spanfx_design *d, int format, int32_t out[4], char *err, size_t errlen);

/* The float side of the stream, for the reference: the values the host computed, before the
 * boundary quantisation. Shapes as the code arrays of spanfx_stream. */
typedef struct spanfx_stream_float {
    const double *color;        /* n_verts x 3 */
    const double *flat;         /* n_prims x 3 */
    const double *normal;       /* n_verts x 3 */
    const double *mat_ambient;  /* n_materials x 3 */
    const double *mat_diffuse;  /* n_materials x n_lights x 3 */
    const double *mat_specular; /* n_materials x n_lights x 3 */
    const double *light;        /* n_lights x 3 */
    const double *half;         /* n_lights x 3 */
    const double *vlight;       /* n_verts x n_lights x 3: per-vertex L of interpolated lights */
    const double *vhalf;        /* n_verts x n_lights x 3: per-vertex H */
    const double *z;            /* n_verts: window depth in [0, 1] */
    const double *invw;         /* n_verts: 1/w (clip w), read under interp = perspective (may be NULL otherwise) */
} spanfx_stream_float;

/* Per primitive of a stream's positions (n_prims + 1 offsets, vertex codes): 1 when the engine
 * takes it as it is (a triangle, or a convex polygon of at most 16 vertices by
 * spanfx_polygon_convex, rtl_model/engine.h), 0 when the host must triangulate it. */
void spanfx_polygons_convex(int64_t n_prims, const int64_t *prim_offsets, const int64_t *xq, const int64_t *yq,
                            uint8_t *convex);

/* The bit-accurate model (rtl_model/engine.h). */
int spanfx_render(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                  spanfx_counters *c, char *err, size_t errlen);
/* The same with the unit-boundary trace on (its records dropped): the path golden vectors are
 * written from, for the test that it draws what spanfx_render draws. */
int spanfx_render_traced(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                         spanfx_counters *c, char *err, size_t errlen);
/* The same, with each primitive's events (n_prims masks, caller-owned; SPANFX_EV_* in engine.h). */
int spanfx_render_events(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                         spanfx_counters *c, uint16_t *prim_events, char *err, size_t errlen);
/* spanfx_render_events on `threads` threads (1 to SPANFX_MAX_THREADS, engine.h): the same frame,
 * ids, events and counters bit for bit. prim_events may be NULL. */
int spanfx_render_threads(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                          spanfx_counters *c, uint16_t *prim_events, int threads, char *err, size_t errlen);
/* The kernel a frame started now draws its fitting Gouraud and flat rows with: 2 eight fragments
 * at a time with AVX-512 (rtl_model/span512.h), 1 with AVX2 (span256.h), 0 the scalar loop (the
 * processor has neither, the build is portable, or SPANFX_SPAN512=0 / SPANFX_SPAN256=0 in the
 * environment put them aside). Every kernel draws the same frame. */
int spanfx_span_kernel(void);
/* The AVX2 kernels a frame of the default design started now takes for its Phong stages and
 * depth writes, as bits: 1 the normaliser (rtl_model/norm256.h), 2 the shader (shade256.h), 4 the
 * depth unit's block writes (depth256.h); none where the processor lacks AVX2, the build is
 * portable, or SPANFX_NORM256=0, SPANFX_SHADE256=0, SPANFX_DEPTH256=0 put them aside. Other
 * designs take them where their formats are the kernels' (each header says which). The same
 * frames with or without. */
int spanfx_stage_kernels(void);

/* Area estimate (rtl_model/area.h) of the chip this stream needs under design d: total GE, and
 * GE per unit into by_unit (SPANFX_UNIT_COUNT entries). omitted (SPANFX_UNIT_COUNT entries)
 * receives, per unit, why it is left out, or NULL when present (static strings). */
double spanfx_area_estimate(const spanfx_design *d, const spanfx_stream *s, double *by_unit, const char **omitted);
/* The datapaths of the chip the stream needs (rtl_model/presence.h), into out (5 ints):
 * position integer bits, colour channels (1 or 3), grey stream (0/1), depth unit (0/1), and
 * with depth_test auto whether primitives overlap (0/1; -1 when not asked). */
void spanfx_chip_summary(const spanfx_design *d, const spanfx_stream *s, int *out);
/* All of the chip's presence (presence.h), into out (SPANFX_CHIP_FIELDS ints): position bits,
 * interpolated, phong, specular, interp_lights, n_lights, max_shininess, depth, overlap,
 * color_channels, grey, persp. pyharness/synth.py builds the chip's RTL units from it. */
#define SPANFX_CHIP_FIELDS 12
void spanfx_chip_units(const spanfx_design *d, const spanfx_stream *s, int *out);
/* spanfx_area_estimate for a chip given as spanfx_chip_units reports it (its position bits, out[0],
 * come from the design and are not read): the area model against synthesized units
 * (pyharness/synth.py, tests/test_area_calibration.py) without a stream. */
double spanfx_area_of_chip(const spanfx_design *d, const int *chip, double *by_unit, const char **omitted);
/* The parts of that chip (area.h): unit, kind, count, a, b per part into out (5 ints each, up to
 * SPANFX_MAX_PARTS) and their roles into what; returns their number. */
int spanfx_area_parts_of_chip(const spanfx_design *d, const int *chip, int *out, const char **what);
/* GE of a part's components, before its unit's calibration (area.h). */
double spanfx_component_ge_of(int kind, int count, int a, int b);

/* The perspective divider alone (rtl_model/persp.h) on one span of n pixels of the colour
 * accumulators sQ(dda_int_bits).(dda_frac_bits): start and step hold na attribute channels (a q)
 * and then q; out (na x n, channel-major) receives a = A / Q by the design's persp_method. *sat
 * receives the divider's saturations, cycles[0] the span's busy cycles and cycles[1] the divider's
 * pipeline depth. */
int spanfx_persp(const spanfx_design *d, int64_t n, int na, const int64_t *start, const int64_t *step, int64_t *out,
                 uint64_t *sat, uint64_t *cycles, char *err, size_t errlen);

/* The normaliser unit alone (rtl_model/normalise.h) on n normals given as n x 3 register codes
 * sQ1.(normal_dda_frac_bits); out: n x 3 codes sQ1.(unit_frac_bits). *degenerate receives the
 * number of zero outputs for N.N below one LSB. */
int spanfx_normalise(const spanfx_design *d, int64_t n, const int64_t *in, int64_t *out, uint64_t *degenerate,
                     char *err, size_t errlen);
/* Its cost: cycles per pixel pipelined and iterative (one shared multiplier), and ROM bits. */
int spanfx_normaliser_cost(const spanfx_design *d, int *cycles_pipelined, int *cycles_iterative, int64_t *rom_bits,
                           char *err, size_t errlen);

/* The cycle model's timing of the units the stream's chip has (rtl_model/cycles.h), which
 * tests/test_rtl.py measures in the RTL: latency and initiation interval of the reciprocal, the
 * normaliser and the power unit, the shader's latency (with its power unit) and the pipeline
 * fill (a span taken to its first write). */
enum {
    SPANFX_TIMING_RECIP_LATENCY = 0,
    SPANFX_TIMING_RECIP_INTERVAL,
    SPANFX_TIMING_NORM_LATENCY,
    SPANFX_TIMING_NORM_INTERVAL,
    SPANFX_TIMING_POWER_LATENCY,
    SPANFX_TIMING_POWER_INTERVAL,
    SPANFX_TIMING_SHADER_LATENCY,
    SPANFX_TIMING_FILL,
    SPANFX_TIMING_COUNT
};
void spanfx_unit_timing(const spanfx_design *d, const spanfx_stream *s, int64_t out[SPANFX_TIMING_COUNT]);

/* A unit's table as the model holds it: SPANFX_TABLE_NORM the normaliser's (normalise.h),
 * SPANFX_TABLE_POWER the power unit's for shininess n (power.h: lut and lut_lerp),
 * SPANFX_TABLE_RECIP the reciprocal's seed ROM (recip.h: nr). Writes up to cap entries into out;
 * returns how many the table has (0 for a method without one), or -1 with a message. The RTL's
 * tables are generated apart (pyharness/rtl.py) and checked against these. */
enum { SPANFX_TABLE_NORM = 0, SPANFX_TABLE_POWER = 1, SPANFX_TABLE_RECIP = 2 };
int64_t spanfx_unit_table(const spanfx_design *d, int which, int n, int64_t *out, int64_t cap, char *err,
                          size_t errlen);

/* The specular power unit alone (rtl_model/power.h): y = x^n for n codes x in uQ1.(power_frac_bits). */
int spanfx_power(const spanfx_design *d, int shininess, int64_t n, const int64_t *x, int64_t *y, char *err,
                 size_t errlen);

/* The double-precision reference (csrc/reference.c), sharing with the model only the stream: the
 * same quantised positions (coverage by exact edge functions at pixel centres, top-left rule)
 * and the float values of f, evaluated exactly at each pixel centre: flat colour; Gouraud colour
 * by barycentric interpolation (convex polygons: the scanline method); Phong by the same
 * interpolation of the normal (and of L and H for interpolated lights), exact normalisation (a
 * zero normal gets the ambient term only) and the shading model of shader.h with the exact
 * power. Visibility by exact z when depth_test is on, or auto and two primitives cover a common
 * pixel centre (its own coverage test), else stream order. rgb: width x height x 3 doubles,
 * unclamped, 0 where nothing is drawn; prim_id as in spanfx_render. */
int spanfx_reference(const spanfx_design *d, const spanfx_stream *s, const spanfx_stream_float *f, double *rgb,
                     int32_t *prim_id, char *err, size_t errlen);

/* What the reference tells beside its image: the exact shading inputs of each Phong pixel, from
 * which the harness evaluates the design's error bound at that pixel (pyharness/bounds.py), and
 * how it resolved visibility. shade: NULL, or width x height x (1 + 4 n_lights) floats
 * (caller-owned, overwritten; zero where no Phong pixel is drawn): |N| of the interpolated normal
 * before normalisation, then per light N.L, x (N.H, or R.V for shade_model phong), and the
 * lengths of the interpolated L and H before normalisation (1 for a frame-constant light).
 * depth: set to 1 when visibility was resolved by exact depth, 0 for stream order. */
typedef struct spanfx_reference_aux {
    float *shade;
    int depth;
} spanfx_reference_info;

int spanfx_reference_aux(const spanfx_design *d, const spanfx_stream *s, const spanfx_stream_float *f, double *rgb,
                         int32_t *prim_id, spanfx_reference_info *aux, char *err, size_t errlen);

/* The shading-error figures of a frame (pyharness/metrics.py, docs/metrics.md): pixels both
 * sides cover, those only one covers, those where another primitive won (and their largest
 * error), and over the measured channels (those both cover, less the other-primitive pixels
 * when depth_unit) the histogram of |model - code| for code = rint(clamp(ref, 0, 1) (2^n - 1))
 * in hist[SPANFX_ERROR_HIST], the sums of the signed error and its square (exact integers), the
 * sum of squares and the largest |error| against the unrounded value. over[] (room for n_pix)
 * receives, in raster order, the pixels both drew with the same primitive whose largest
 * channel error exceeds over_lsb: the only pixels a bound of at least over_lsb can fail. */
#define SPANFX_ERROR_HIST 65536
typedef struct spanfx_frame_error_figures {
    int64_t pixels_covered, coverage_mismatch, primitive_mismatch, visibility_max, channels_measured;
    int64_t sum_err, sum_err2, hist_len, n_over;
    double sum_exact2, max_exact;
} spanfx_frame_error_figures;

int spanfx_frame_errors(int64_t n_pix, const uint16_t *model, const int32_t *model_id, const double *ref,
                        const int32_t *ref_id, int out_bits, int depth_unit, double over_lsb, int64_t *hist,
                        int64_t *over, spanfx_frame_error_figures *st, char *err, size_t errlen);

#endif
