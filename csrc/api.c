/* api.c: design-point access and the boundary quantiser of the public API (spanfx.h). */
#include "spanfx.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

const char *spanfx_version(void) { return SPANFX_VERSION; }

size_t spanfx_design_size(void) { return sizeof(spanfx_design); }
void spanfx_design_default(spanfx_design *d) { spanfx_design_set_default(d); }
size_t spanfx_counters_size(void) { return sizeof(spanfx_counters); }
int spanfx_unit_count(void) { return SPANFX_UNIT_COUNT; }

int spanfx_design_field_count(void)
{
    int n;
    spanfx_design_fields(&n);
    return n;
}

int spanfx_design_field_info(int i, const char **name, int *kind, double *min, double *max,
                             const char **choices, const char **doc)
{
    int n;
    const spanfx_field *f = spanfx_design_fields(&n);
    if (i < 0 || i >= n) return -1;
    *name = f[i].name;
    *kind = (int)f[i].kind;
    *min = f[i].min;
    *max = f[i].max;
    *choices = f[i].choices;
    *doc = f[i].doc;
    return 0;
}

static const spanfx_field *find_field(const char *name)
{
    int n;
    const spanfx_field *f = spanfx_design_fields(&n);
    for (int i = 0; i < n; i++)
        if (strcmp(f[i].name, name) == 0) return &f[i];
    return NULL;
}

int spanfx_design_set(spanfx_design *d, const char *name, double value, char *err, size_t errlen)
{
    const spanfx_field *f = find_field(name);
    if (!f) {
        snprintf(err, errlen, "unknown design field '%s'", name);
        return -1;
    }
    if (!(value >= f->min && value <= f->max)) {
        snprintf(err, errlen, "design field %s = %g is out of range [%g, %g] (%s)", name, value, f->min,
                 f->max, f->doc);
        return -1;
    }
    char *p = (char *)d + f->offset;
    if (f->kind == SPANFX_FIELD_REAL) {
        memcpy(p, &value, sizeof value);
        return 0;
    }
    if (value != floor(value)) {
        snprintf(err, errlen, "design field %s = %g must be an integer", name, value);
        return -1;
    }
    int32_t x = (int32_t)value;
    memcpy(p, &x, sizeof x);
    return 0;
}

int spanfx_design_get(const spanfx_design *d, const char *name, double *value, char *err, size_t errlen)
{
    const spanfx_field *f = find_field(name);
    if (!f) {
        snprintf(err, errlen, "unknown design field '%s'", name);
        return -1;
    }
    const char *p = (const char *)d + f->offset;
    if (f->kind == SPANFX_FIELD_REAL) {
        memcpy(value, p, sizeof *value);
    } else {
        int32_t x;
        memcpy(&x, p, sizeof x);
        *value = x;
    }
    return 0;
}

int spanfx_design_validate(const spanfx_design *d, char *err, size_t errlen)
{
    return spanfx_design_check(d, err, errlen);
}

/* round(v * 2^frac) with mode, v finite and |v * 2^frac| < 2^52 (so floor and the fraction
 * are exact in double). */
static int64_t round_scaled(double v, int frac, fx_round mode)
{
    double s = ldexp(v, frac);
    double fl = floor(s);
    double fr = s - fl;
    int64_t q = (int64_t)fl;
    if (mode == FX_TRUNC) return q;
    if (fr > 0.5 || (fr == 0.5 && (mode == FX_HALF_UP || (q & 1)))) q += 1;
    return q;
}

static int quant_positions(const spanfx_design *d, int64_t n, const double *v, int64_t *out,
                           const char *what, char *err, size_t errlen)
{
    fx_fmt f = fx_sq(d->coord_int_bits, d->subpixel_bits);
    double lim = ldexp(1.0, d->coord_int_bits);
    for (int64_t i = 0; i < n; i++) {
        if (!isfinite(v[i]) || fabs(v[i]) >= lim) {
            snprintf(err, errlen, "stream: %s[%lld] = %g is %s sQ%d.%d (|%s| < %g pixels)", what, (long long)i,
                     v[i], isfinite(v[i]) ? "outside" : "not a number in", d->coord_int_bits,
                     d->subpixel_bits, what, lim);
            return -1;
        }
        int64_t q = round_scaled(v[i], d->subpixel_bits, (fx_round)d->pos_round);
        if (q > fx_max(f) || q < fx_min(f)) {
            snprintf(err, errlen, "stream: %s[%lld] = %g rounds outside sQ%d.%d", what, (long long)i, v[i],
                     d->coord_int_bits, d->subpixel_bits);
            return -1;
        }
        out[i] = q;
    }
    return 0;
}

static int quant_colors(const spanfx_design *d, int64_t n, const double *v, int64_t *out,
                        const char *what, uint64_t *sat, char *err, size_t errlen)
{
    fx_fmt f = fx_uq(d->color_int_bits, d->color_frac_bits);
    double top = ldexp((double)fx_max(f), -d->color_frac_bits);
    for (int64_t i = 0; i < n; i++) {
        if (!isfinite(v[i])) {
            snprintf(err, errlen, "stream: %s[%lld][%lld] is %g; colours must be finite", what,
                     (long long)(i / 3), (long long)(i % 3), v[i]);
            return -1;
        }
        if (v[i] < 0.0 || v[i] > top) {
            /* Clamp first so that the scaled value stays exact; the rounding may still saturate. */
            (*sat)++;
            out[i] = v[i] < 0.0 ? 0 : fx_max(f);
            continue;
        }
        int64_t q = round_scaled(v[i], d->color_frac_bits, (fx_round)d->color_round);
        out[i] = fx_narrow(q, 0, f, FX_TRUNC, FX_SAT, sat);
    }
    return 0;
}

int spanfx_quantize_stream(const spanfx_design *d, int64_t n_prims, int64_t n_verts, const double *x,
                           const double *y, const double *color, const double *flat, int64_t *xq,
                           int64_t *yq, int64_t *color_q, int64_t *flat_q, uint64_t *sat, char *err,
                           size_t errlen)
{
    if (spanfx_design_check(d, err, errlen) != 0) return -1;
    if (quant_positions(d, n_verts, x, xq, "x", err, errlen) != 0) return -1;
    if (quant_positions(d, n_verts, y, yq, "y", err, errlen) != 0) return -1;
    if (quant_colors(d, n_verts * 3, color, color_q, "color", sat, err, errlen) != 0) return -1;
    if (quant_colors(d, n_prims * 3, flat, flat_q, "flat_color", sat, err, errlen) != 0) return -1;
    return 0;
}

int spanfx_render(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                  spanfx_counters *c, char *err, size_t errlen)
{
    return spanfx_engine_run(d, s, rgb, prim_id, c, err, errlen);
}
