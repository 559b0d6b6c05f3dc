/* api.c: design-point access, the boundary quantiser and the unit-level entry points of the
 * public API (spanfx.h). */
#include "spanfx.h"

#include "../rtl_model/persp.h"
#include "../rtl_model/spandda.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../rtl_model/area.h"
#include "../rtl_model/cycles.h"
#include "../rtl_model/depth.h"
#include "../rtl_model/presence.h"
#include "../rtl_model/normalise.h"
#include "../rtl_model/polygon.h"
#include "../rtl_model/power.h"
#include "../rtl_model/recip.h"
#include "../rtl_model/shader.h"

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
    if (!(value >= f->min && value <= f->max) && !(f->kind == SPANFX_FIELD_AUTO && value == 0)) {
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

static int quantize_format(const spanfx_design *d, int format, fx_fmt *fp, fx_round *rp, char *err, size_t errlen)
{
    if (spanfx_design_check(d, err, errlen) != 0) return -1;
    fx_fmt f;
    fx_round rnd = (fx_round)d->color_round;
    switch (format) {
    case SPANFX_FMT_POSITION: f = fx_sq(spanfx_coord_int_bits(d), d->subpixel_bits); rnd = (fx_round)d->pos_round; break;
    case SPANFX_FMT_COLOR: f = fx_uq(d->color_int_bits, d->color_frac_bits); break;
    case SPANFX_FMT_NORMAL: f = fx_sq(1, d->normal_frac_bits); break;
    case SPANFX_FMT_UNIT: f = fx_sq(1, d->unit_frac_bits); break;
    case SPANFX_FMT_DEPTH: f = fx_uq(0, spanfx_depth_bits(d)); rnd = FX_HALF_EVEN; break;
    case SPANFX_FMT_INVW: f = fx_uq(1, d->persp_frac_bits); rnd = FX_HALF_EVEN; break;
    default: snprintf(err, errlen, "quantize: unknown format %d", format); return -1;
    }
    *fp = f;
    *rp = rnd;
    return 0;
}

int spanfx_quantize_format(const spanfx_design *d, int format, int32_t out[4], char *err, size_t errlen)
{
    fx_fmt f;
    fx_round rnd;
    if (quantize_format(d, format, &f, &rnd, err, errlen) != 0) return -1;
    out[0] = f.is_signed;
    out[1] = f.int_bits;
    out[2] = f.frac_bits;
    out[3] = (int32_t)rnd;
    return 0;
}

int spanfx_quantize(const spanfx_design *d, int format, int64_t n, int cols, const double *in, int64_t *out,
                    uint64_t *sat, const char *what, char *err, size_t errlen)
{
    fx_fmt f;
    fx_round rnd;
    if (quantize_format(d, format, &f, &rnd, err, errlen) != 0) return -1;
    if (cols < 1) cols = 1;
    /* 1/w, normalised per primitive, lies in (0, 1]: its codes run from one LSB (never zero, the
     * divisor) to 1 exactly */
    const int invw = format == SPANFX_FMT_INVW;
    const double hi = invw ? 1.0 : ldexp((double)fx_max(f), -f.frac_bits);
    const double lo = invw ? ldexp(1.0, -f.frac_bits) : ldexp((double)fx_min(f), -f.frac_bits);
    const int64_t code_lo = invw ? 1 : fx_min(f), code_hi = invw ? INT64_C(1) << f.frac_bits : fx_max(f);
    for (int64_t i = 0; i < n; i++) {
        const double v = in[i];
        if (isfinite(v) && v >= lo && v <= hi) {
            out[i] = fx_narrow(round_scaled(v, f.frac_bits, rnd), 0, f, FX_TRUNC, FX_SAT, sat);
            continue;
        }
        char where[64]; /* named only when the value is refused or clamped: formatting costs more than quantising */
        if (cols > 1) snprintf(where, sizeof where, "%s[%lld][%lld]", what, (long long)(i / cols), (long long)(i % cols));
        else snprintf(where, sizeof where, "%s[%lld]", what, (long long)i);
        if (!isfinite(v)) {
            snprintf(err, errlen, "stream: %s is %g, not a number in %cQ%d.%d; values must be finite", where, v,
                     f.is_signed ? 's' : 'u', f.int_bits, f.frac_bits);
            return -1;
        }
        if (v < lo || v > hi) {
            if (format == SPANFX_FMT_POSITION) {
                snprintf(err, errlen, "stream: %s = %g is outside sQ%d.%d (|%s| < %g pixels)", where, v, f.int_bits,
                         f.frac_bits, what, ldexp(1.0, f.int_bits));
                return -1;
            }
            /* Clamp before scaling so that the scaled value stays exact. */
            (*sat)++;
            out[i] = v < lo ? code_lo : code_hi;
            continue;
        }
    }
    return 0;
}

int spanfx_render(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                  spanfx_counters *c, char *err, size_t errlen)
{
    return spanfx_engine_run(d, s, rgb, prim_id, c, NULL, NULL, err, errlen);
}

int spanfx_render_traced(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                         spanfx_counters *c, char *err, size_t errlen)
{
    spanfx_trace tr;
    spanfx_trace_init(&tr);
    int rc = spanfx_engine_run(d, s, rgb, prim_id, c, &tr, NULL, err, errlen);
    if (rc == 0 && tr.failed) {
        snprintf(err, errlen, "out of memory for the trace");
        rc = -1;
    }
    spanfx_trace_free(&tr);
    return rc;
}

int spanfx_render_events(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                         spanfx_counters *c, uint16_t *prim_events, char *err, size_t errlen)
{
    return spanfx_engine_run(d, s, rgb, prim_id, c, NULL, prim_events, err, errlen);
}

int spanfx_render_threads(const spanfx_design *d, const spanfx_stream *s, uint16_t *rgb, int32_t *prim_id,
                          spanfx_counters *c, uint16_t *prim_events, int threads, char *err, size_t errlen)
{
    return spanfx_engine_run_threads(d, s, rgb, prim_id, c, NULL, prim_events, threads, err, errlen);
}

int spanfx_span_kernel(void)
{
    return spanfx_engine_span_kernel();
}

int spanfx_stage_kernels(void)
{
    spanfx_design d;
    spanfx_design_set_default(&d);
    d.height = 1;
    spanfx_norm_unit nu;
    spanfx_norm_init(&nu, &d);
    spanfx_shader_unit su;
    spanfx_shader_init(&su, &d, 0, NULL, NULL, 3);
    spanfx_depth_unit du;
    int depth = 0;
    if (spanfx_depth_alloc(&du, &d, 1) == 0) {
        depth = du.kernel;
        spanfx_depth_free(&du);
    }
    return (nu.kernel ? 1 : 0) | (su.kernel ? 2 : 0) | (depth ? 4 : 0);
}

void spanfx_polygons_convex(int64_t n_prims, const int64_t *prim_offsets, const int64_t *xq, const int64_t *yq,
                            uint8_t *convex)
{
    for (int64_t p = 0; p < n_prims; p++) {
        const int64_t v = prim_offsets[p], n = prim_offsets[p + 1] - v;
        convex[p] = (uint8_t)(n <= 3 || (n <= SPANFX_POLY_MAX_VERTS && spanfx_polygon_convex(xq + v, yq + v, (int)n)));
    }
}

int spanfx_persp(const spanfx_design *d, int64_t n, int na, const int64_t *start, const int64_t *step, int64_t *out,
                 uint64_t *sat, uint64_t *cycles, char *err, size_t errlen)
{
    if (spanfx_design_check(d, err, errlen) != 0) return -1;
    if (na < 1 || na > SPANFX_MAX_CHANNELS - 1 || n < 0) {
        snprintf(err, errlen, "persp: %d channels and %lld pixels; it takes 1 to %d channels", na, (long long)n,
                 SPANFX_MAX_CHANNELS - 1);
        return -1;
    }
    spanfx_persp_unit u;
    const fx_fmt reg = fx_sq(d->dda_int_bits, d->dda_frac_bits);
    spanfx_persp_init(&u, d, reg);
    int64_t *q = malloc((size_t)(n > 0 ? n : 1) * sizeof *q);
    if (!q) {
        snprintf(err, errlen, "persp: out of memory for %lld pixels", (long long)n);
        return -1;
    }
    /* the span DDA's values, then the divider on them */
    int64_t *o[SPANFX_MAX_CHANNELS];
    for (int ch = 0; ch < na; ch++) {
        o[ch] = out + ch * n;
        spanfx_span_run(start[ch], step[ch], n, reg, o[ch]);
    }
    o[na] = q;
    spanfx_span_run(start[na], step[na], n, reg, q);
    *sat = 0;
    spanfx_persp_span(&u, start, step, na, n, 0, n, o, sat);
    free(q);
    cycles[0] = spanfx_persp_span_cycles(&u, n, d->pixels_per_clock);
    cycles[1] = (uint64_t)spanfx_persp_latency(&u);
    return 0;
}

int spanfx_normalise(const spanfx_design *d, int64_t n, const int64_t *in, int64_t *out, uint64_t *degenerate,
                     char *err, size_t errlen)
{
    if (spanfx_design_check(d, err, errlen) != 0) return -1;
    spanfx_norm_unit u;
    spanfx_norm_init(&u, d);
    spanfx_counters c;
    memset(&c, 0, sizeof c);
    /* The unit works on channel arrays; the API takes rows, so transpose in chunks. */
    enum { CHUNK = 256 };
    int64_t a[3][CHUNK];
    int32_t b[3][CHUNK];
    const int64_t *const ap[3] = {a[0], a[1], a[2]};
    int32_t *const bp[3] = {b[0], b[1], b[2]};
    for (int64_t k0 = 0; k0 < n; k0 += CHUNK) {
        int64_t m = n - k0 < CHUNK ? n - k0 : CHUNK;
        for (int64_t k = 0; k < m; k++)
            for (int i = 0; i < 3; i++) a[i][k] = in[(k0 + k) * 3 + i];
        spanfx_norm_run(&u, ap, m, bp, &c);
        for (int64_t k = 0; k < m; k++)
            for (int i = 0; i < 3; i++) out[(k0 + k) * 3 + i] = b[i][k];
    }
    *degenerate = c.norm_degenerate;
    return 0;
}

int spanfx_normaliser_cost(const spanfx_design *d, int *cycles_pipelined, int *cycles_iterative, int64_t *rom_bits,
                           char *err, size_t errlen)
{
    if (spanfx_design_check(d, err, errlen) != 0) return -1;
    spanfx_norm_unit u;
    spanfx_norm_init(&u, d);
    *cycles_pipelined = spanfx_norm_cycles(&u, 1);
    *cycles_iterative = spanfx_norm_cycles(&u, 0);
    *rom_bits = spanfx_norm_rom_bits(&u);
    return 0;
}

int spanfx_power(const spanfx_design *d, int shininess, int64_t n, const int64_t *x, int64_t *y, char *err,
                 size_t errlen)
{
    if (spanfx_design_check(d, err, errlen) != 0) return -1;
    if (shininess < 1 || shininess > 2048) {
        snprintf(err, errlen, "power: shininess %d outside 1..2048", shininess);
        return -1;
    }
    spanfx_power_unit *u = malloc(sizeof *u);
    if (!u) {
        snprintf(err, errlen, "power: out of memory");
        return -1;
    }
    spanfx_power_init(u, d);
    spanfx_power_load(u, shininess);
    const int64_t one = INT64_C(1) << d->power_frac_bits;
    for (int64_t k = 0; k < n; k++) {
        if (x[k] < 0 || x[k] > one) {
            snprintf(err, errlen, "power: x[%lld] = %lld outside [0, %lld]", (long long)k, (long long)x[k],
                     (long long)one);
            free(u);
            return -1;
        }
        y[k] = spanfx_power_eval(u, x[k]);
    }
    free(u);
    return 0;
}

void spanfx_unit_timing(const spanfx_design *d, const spanfx_stream *s, int64_t out[SPANFX_TIMING_COUNT])
{
    spanfx_presence p;
    spanfx_chip_presence(d, s, &p);
    spanfx_recip_unit r;
    spanfx_recip_init(&r, d);
    spanfx_norm_unit nu;
    spanfx_norm_init(&nu, d);
    spanfx_power_unit *pw = malloc(sizeof *pw);
    int power_lat = 0, power_ii = 0;
    if (pw) {
        spanfx_power_init(pw, d);
        spanfx_power_load(pw, p.max_shininess);
        power_lat = d->power_pipelined ? spanfx_power_latency(pw, p.max_shininess) : spanfx_power_cycles(pw, 0);
        power_ii = spanfx_power_cycles(pw, d->power_pipelined);
        free(pw);
    }
    out[SPANFX_TIMING_RECIP_LATENCY] = out[SPANFX_TIMING_RECIP_INTERVAL] = spanfx_recip_cycles(&r);
    out[SPANFX_TIMING_NORM_LATENCY] = d->norm_pipelined ? spanfx_norm_latency(&nu) : spanfx_norm_cycles(&nu, 0);
    out[SPANFX_TIMING_NORM_INTERVAL] = spanfx_norm_cycles(&nu, d->norm_pipelined);
    out[SPANFX_TIMING_POWER_LATENCY] = power_lat;
    out[SPANFX_TIMING_POWER_INTERVAL] = power_ii;
    out[SPANFX_TIMING_SHADER_LATENCY] = SPANFX_SHADER_DEPTH + (p.specular ? power_lat : 0);
    out[SPANFX_TIMING_FILL] = (int64_t)spanfx_pipeline_fill(d, &p);
}

int64_t spanfx_unit_table(const spanfx_design *d, int which, int n, int64_t *out, int64_t cap, char *err,
                          size_t errlen)
{
    if (spanfx_design_check(d, err, errlen) != 0) return -1;
    int64_t count = 0;
    if (which == SPANFX_TABLE_NORM) {
        spanfx_norm_unit u;
        spanfx_norm_init(&u, d);
        for (int k = 0; k < u.lut_entries && k < cap; k++) out[k] = u.lut[k];
        count = u.lut_entries;
    } else if (which == SPANFX_TABLE_POWER) {
        if (n < 1 || n > 2048) {
            snprintf(err, errlen, "table: shininess %d outside 1..2048", n);
            return -1;
        }
        spanfx_power_unit *u = malloc(sizeof *u);
        if (!u) {
            snprintf(err, errlen, "table: out of memory");
            return -1;
        }
        spanfx_power_init(u, d);
        spanfx_power_load(u, n);
        count = (u->method == SPANFX_POW_LUT || u->method == SPANFX_POW_LUT_LERP) ? (INT64_C(1) << u->k) + 1 : 0;
        for (int64_t k = 0; k < count && k < cap; k++) out[k] = u->table[k];
        free(u);
    } else if (which == SPANFX_TABLE_RECIP) {
        spanfx_recip_unit u;
        spanfx_recip_init(&u, d);
        count = d->recip_method == SPANFX_RECIP_NR ? INT64_C(1) << u.seed_bits : 0;
        for (int64_t k = 0; k < count && k < cap; k++) out[k] = u.rom[k];
    } else {
        snprintf(err, errlen, "table: unknown table %d", which);
        return -1;
    }
    return count;
}

double spanfx_area_estimate(const spanfx_design *d, const spanfx_stream *s, double *by_unit, const char **omitted)
{
    spanfx_presence p;
    spanfx_chip_presence(d, s, &p);
    for (int u = 0; u < SPANFX_UNIT_COUNT; u++) omitted[u] = spanfx_unit_omitted(u, &p);
    return spanfx_area(d, &p, by_unit);
}

double spanfx_area_of_chip(const spanfx_design *d, const int *chip, double *by_unit, const char **omitted)
{
    const spanfx_presence p = {.interpolated = chip[1], .phong = chip[2], .specular = chip[3], .interp_lights = chip[4],
                               .n_lights = chip[5], .max_shininess = chip[6], .depth = chip[7], .overlap = chip[8],
                               .color_channels = chip[9], .grey = chip[10], .persp = chip[11]};
    for (int u = 0; u < SPANFX_UNIT_COUNT; u++) omitted[u] = spanfx_unit_omitted(u, &p);
    return spanfx_area(d, &p, by_unit);
}

int spanfx_area_parts_of_chip(const spanfx_design *d, const int *chip, int *out, const char **what)
{
    const spanfx_presence p = {.interpolated = chip[1], .phong = chip[2], .specular = chip[3], .interp_lights = chip[4],
                               .n_lights = chip[5], .max_shininess = chip[6], .depth = chip[7], .overlap = chip[8],
                               .color_channels = chip[9], .grey = chip[10], .persp = chip[11]};
    spanfx_part parts[SPANFX_MAX_PARTS];
    const int n = spanfx_area_parts(d, &p, parts);
    for (int k = 0; k < n; k++) {
        int *o = out + 5 * k;
        o[0] = parts[k].unit;
        o[1] = parts[k].kind;
        o[2] = parts[k].count;
        o[3] = parts[k].a;
        o[4] = parts[k].b;
        what[k] = parts[k].what;
    }
    return n;
}

double spanfx_component_ge_of(int kind, int count, int a, int b)
{
    const spanfx_part q = {.unit = -1, .kind = kind, .count = count, .a = a, .b = b, .what = ""};
    return spanfx_component_ge(&q);
}

void spanfx_chip_summary(const spanfx_design *d, const spanfx_stream *s, int *out)
{
    spanfx_presence p;
    spanfx_chip_presence(d, s, &p);
    out[0] = spanfx_coord_int_bits(d);
    out[1] = p.color_channels;
    out[2] = p.grey;
    out[3] = p.depth;
    out[4] = p.overlap;
}

void spanfx_chip_units(const spanfx_design *d, const spanfx_stream *s, int *out)
{
    spanfx_presence p;
    spanfx_chip_presence(d, s, &p);
    const int v[SPANFX_CHIP_FIELDS] = {spanfx_coord_int_bits(d), p.interpolated, p.phong, p.specular, p.interp_lights,
                                       p.n_lights, p.max_shininess, p.depth, p.overlap, p.color_channels, p.grey,
                                       p.persp};
    for (int k = 0; k < SPANFX_CHIP_FIELDS; k++) out[k] = v[k];
}
