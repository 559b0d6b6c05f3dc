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
/* Sets a field by name (enums by index, bools 0/1); checks type and range of that field. */
int spanfx_design_set(spanfx_design *d, const char *name, double value, char *err, size_t errlen);
int spanfx_design_get(const spanfx_design *d, const char *name, double *value, char *err, size_t errlen);
int spanfx_design_validate(const spanfx_design *d, char *err, size_t errlen);

size_t spanfx_counters_size(void);
int spanfx_unit_count(void);
/* spanfx_unit_name(int) is declared in counters.h. */

/* Host side of the engine boundary: float stream to codes, with the design's rounding.
 * x, y: n_verts positions in pixels; color: n_verts x 3; flat: n_prims x 3. Positions outside
 * sQ(coord_int_bits).(subpixel_bits) and NaN anywhere are errors naming the array and index;
 * colours saturate to uQ(color_int_bits).(color_frac_bits), each saturation counted in *sat. */
int spanfx_quantize_stream(const spanfx_design *d, int64_t n_prims, int64_t n_verts, const double *x,
                           const double *y, const double *color, const double *flat, int64_t *xq,
                           int64_t *yq, int64_t *color_q, int64_t *flat_q, uint64_t *sat, char *err,
                           size_t errlen);

/* The bit-accurate model (rtl_model/engine.h). */
int spanfx_render(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                  spanfx_counters *c, char *err, size_t errlen);

/* The double-precision reference: the same quantised positions (coverage by exact edge
 * functions at pixel centres, top-left rule), the float colours color (n_verts x 3) and flat
 * (n_prims x 3) evaluated exactly by barycentric interpolation. rgb: width x height x 3 doubles,
 * unclamped, 0 where nothing is drawn; prim_id as in spanfx_render. */
int spanfx_reference(const spanfx_design *d, const spanfx_stream *s, const double *color,
                     const double *flat, double *rgb, int32_t *prim_id, char *err, size_t errlen);

#endif
