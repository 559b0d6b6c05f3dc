/* spanfx-sim: replays a golden vector directory through the C model, without Python.
 *
 * Reads DIR/manifest.json (design point, file layouts, record counts, sha256), checks every file
 * against it, rebuilds the engine input stream from the stimulus files (lights, materials,
 * setup_in, setup_attr_in), runs the model with a trace, and compares every unit boundary and
 * every unit-level file record by record, bit for bit.
 * Exit status: 0 all match; 1 a mismatch (the first one is printed: file, unit, record, its
 * primitive, scanline, pixel, channel, the field, expected and actual values); 2 bad usage or a
 * missing, malformed, truncated or altered file, or a manifest that does not fit this model.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "../../rtl_model/polygon.h"
#include "../../rtl_model/trace.h"
#include "../spanfx.h"
#include "../vectors.h"
#include "../vectors_units.h"
#include "json.h"
#include "sha256.h"

#define FORMAT_VERSION 2 /* 2: the chip, depth and polygon files, auto fields */

static const char *const USAGE =
    "usage: spanfx-sim [--quiet] DIR\n"
    "\n"
    "Replays the golden vectors in DIR (written by `spanfx vectors`) through the C model and\n"
    "compares every unit boundary bit for bit.\n"
    "Exit status: 0 all records match, 1 a mismatch (the first is printed), 2 a missing,\n"
    "malformed, truncated or altered file, or a manifest this model cannot replay.\n"
    "\n"
    "example: build/spanfx-sim vectors/teapot_gouraud\n";

typedef struct vfile {
    spanfx_vlayout l;
    char *data;   /* whole file */
    size_t n;     /* records */
} vfile;

/* snprintf for messages: a message cut at the buffer's end is still a message. */
#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
static void msgf(char *buf, size_t n, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, n, fmt, ap);
    va_end(ap);
}

#define MANIFEST_MAX_BYTES ((size_t)64 << 20)
#define VECTOR_MAX_BYTES ((size_t)16 << 30)

static int fail2(const char *msg)
{
    fprintf(stderr, "spanfx-sim: %s\n", msg);
    return 2;
}

/* Reads a regular file of at most max bytes whole. A FIFO, a device or a directory is refused
 * before it is opened (opening a FIFO would wait for a writer; /dev/zero never ends), and so
 * is a file longer than max: what the format or the manifest allows bounds every read. */
static char *read_all(const char *path, size_t max, const char *why, size_t *len, char *err, size_t errlen)
{
    struct stat st;
    if (stat(path, &st) != 0) {
        msgf(err, errlen, "cannot read %s: %s", path, strerror(errno));
        return NULL;
    }
    if (!S_ISREG(st.st_mode)) {
        msgf(err, errlen, "%s: not a regular file (%s); expected a file", path,
             S_ISFIFO(st.st_mode) ? "a FIFO" : S_ISDIR(st.st_mode) ? "a directory" :
             S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode) ? "a device" : "a special file");
        return NULL;
    }
    if ((unsigned long long)st.st_size > (unsigned long long)max) {
        msgf(err, errlen, "%s: %lld bytes, more than the %zu %s", path, (long long)st.st_size, max, why);
        return NULL;
    }
    FILE *f = fopen(path, "rb");
    if (!f) {
        msgf(err, errlen, "cannot read %s: %s", path, strerror(errno));
        return NULL;
    }
    const size_t cap = (size_t)st.st_size + 1; /* one more: a file that grew since stat shows it */
    char *buf = malloc(cap + 1);
    size_t n = buf ? fread(buf, 1, cap, f) : 0;
    int bad = ferror(f);
    fclose(f);
    if (!buf || bad) {
        free(buf);
        msgf(err, errlen, "cannot read %s", path);
        return NULL;
    }
    if (n > max || n > (size_t)st.st_size) {
        free(buf);
        msgf(err, errlen, "%s: grew while it was read; more than the %zu %s", path, max, why);
        return NULL;
    }
    buf[n] = '\0';
    *len = n;
    return buf;
}

/* Prefixes err (a message of the C library, "design field ...") with the manifest's path. */
static int design_fail(const char *mpath, char *err, size_t errlen)
{
    char inner[1024];
    snprintf(inner, sizeof inner, "%s", err);
    msgf(err, errlen, "%s: %s", mpath, inner);
    return -1;
}

static int design_from_json(const json *jd, const char *mpath, spanfx_design *d, char *err, size_t errlen)
{
    spanfx_design_default(d);
    if (!jd || jd->type != JSON_OBJECT) {
        msgf(err, errlen, "%s: \"design\" is %s; expected an object with the design point's fields", mpath,
             jd ? "not an object" : "missing");
        return -1;
    }
    for (size_t k = 0; k < jd->n; k++) {
        const char *key = jd->keys[k];
        const json *v = &jd->items[k];
        int nf = spanfx_design_field_count(), found = -1, kind = 0;
        const char *name = NULL, *choices = NULL, *doc = NULL;
        double lo, hi;
        for (int i = 0; i < nf; i++) {
            spanfx_design_field_info(i, &name, &kind, &lo, &hi, &choices, &doc);
            if (strcmp(name, key) == 0) { found = i; break; }
        }
        if (found < 0) {
            msgf(err, errlen, "%s: design field '%s' is unknown to this model", mpath, key);
            return -1;
        }
        double value;
        if (kind == SPANFX_FIELD_ENUM) {
            if (v->type != JSON_STRING) {
                msgf(err, errlen, "%s: design.%s: expected a string, one of %s", mpath, key, choices);
                return -1;
            }
            int idx = 0, hit = -1;
            const char *p = choices;
            size_t len = strlen(v->string);
            while (*p) {
                const char *comma = strchr(p, ',');
                size_t n = comma ? (size_t)(comma - p) : strlen(p);
                if (n == len && strncmp(p, v->string, n) == 0) hit = idx;
                idx++;
                if (!comma) break;
                p = comma + 1;
            }
            if (hit < 0) {
                msgf(err, errlen, "%s: design.%s = \"%s\": expected one of %s", mpath, key, v->string, choices);
                return -1;
            }
            value = hit;
        } else if (kind == SPANFX_FIELD_AUTO && v->type == JSON_NUMBER && v->number == 0) {
            msgf(err, errlen, "%s: design.%s = 0: expected \"auto\" or a number in [%g, %g]", mpath, key, lo, hi);
            return -1;
        } else if (v->type == JSON_BOOL || v->type == JSON_NUMBER) {
            value = v->number;
        } else if (kind == SPANFX_FIELD_AUTO && v->type == JSON_STRING && strcmp(v->string, "auto") == 0) {
            value = 0; /* the C field's code for "auto" */
        } else {
            msgf(err, errlen, "%s: design.%s: expected %s", mpath, key,
                 kind == SPANFX_FIELD_AUTO ? "a number or \"auto\"" : "a number or a boolean");
            return -1;
        }
        if (spanfx_design_set(d, key, value, err, errlen) != 0) return design_fail(mpath, err, errlen);
    }
    if (spanfx_design_validate(d, err, errlen) != 0) return design_fail(mpath, err, errlen);
    return 0;
}

/* Checks one record line (without its newline): hex digits, then the zero padding. */
static int check_line(const char *path, const spanfx_vlayout *l, size_t lineno, const char *line, char *err,
                      size_t errlen)
{
    for (int k = 0; k < l->hex_digits; k++) {
        const unsigned char ch = (unsigned char)line[k];
        if ((ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f') || (ch >= 'A' && ch <= 'F')) continue;
        char shown[8];
        if (ch >= 0x20 && ch < 0x7f) snprintf(shown, sizeof shown, "'%c'", ch);
        else snprintf(shown, sizeof shown, "\\x%02x", ch);
        msgf(err, errlen, "%s: line %zu column %d: %s is not a hex digit (expected %d hex digits per line)", path,
             lineno, k + 1, shown, l->hex_digits);
        return -1;
    }
    int64_t tmp[SPANFX_VF_MAX_FIELDS];
    if (spanfx_vector_unpack(l, line, tmp) != 0) {
        msgf(err, errlen, "%s: line %zu: the %d padding bits above the %d-bit record must be zero", path, lineno,
             4 * l->hex_digits - l->record_bits, l->record_bits);
        return -1;
    }
    return 0;
}

/* Loads and checks one vector file against the manifest and this model's layout. */
/* The files of the perspective divider, which sets written before it lack: none of their records
 * exist in an affine design, so such a set replays with them empty. */
static int persp_file(int kind)
{
    return kind == SPANFX_TR_SETUP_INVW_IN || kind == SPANFX_TR_PERSP || kind == SPANFX_VF_PERSP;
}

static int load_vfile(const char *dir, const char *mpath, const json *files, vfile *vf, int kind, int affine,
                      char *err, size_t errlen)
{
    const json *m = json_get(files, vf->l.file);
    if (!m && affine && persp_file(kind)) return 0;
    if (!m) {
        msgf(err, errlen, "%s: \"files\" has no entry for %s (expected one for every vector file of this model)",
             mpath, vf->l.file);
        return -1;
    }
    const json *jr = json_get(m, "records"), *jd = json_get(m, "hex_digits"), *js = json_get(m, "sha256");
    const json *jf = json_get(m, "fields");
    if (!jr || jr->type != JSON_NUMBER || !jd || jd->type != JSON_NUMBER || !js || js->type != JSON_STRING || !jf ||
        jf->type != JSON_ARRAY) {
        msgf(err, errlen, "%s: files.%s: expected records and hex_digits (numbers), sha256 (a string) and fields "
             "(an array)", mpath, vf->l.file);
        return -1;
    }
    if (!(jr->number >= 0 && jr->number <= 9007199254740992.0 && jr->number == (double)(int64_t)jr->number)) {
        msgf(err, errlen, "%s: files.%s: records = %g; expected a non-negative integer", mpath, vf->l.file,
             jr->number);
        return -1;
    }
    if (!(jd->number == (double)vf->l.hex_digits) || (int)jf->n != vf->l.nfields) {
        msgf(err, errlen, "%s: files.%s: the manifest's layout (%g digits, %zu fields) is not this model's (%d digits, "
             "%d fields)", mpath, vf->l.file, jd->number, jf->n, vf->l.hex_digits, vf->l.nfields);
        return -1;
    }
    for (int i = 0; i < vf->l.nfields; i++) {
        const json *fn = json_get(&jf->items[i], "name"), *fb = json_get(&jf->items[i], "bits");
        if (!fn || fn->type != JSON_STRING || !fb || strcmp(fn->string, vf->l.f[i].name) != 0 ||
            (int)fb->number != vf->l.f[i].bits) {
            msgf(err, errlen, "%s: files.%s: field %d of the manifest (%s, %g bits) is not this model's %s (%d bits)",
                 mpath, vf->l.file, i, fn && fn->type == JSON_STRING ? fn->string : "?",
                 fb && fb->type == JSON_NUMBER ? fb->number : -1.0, vf->l.f[i].name, vf->l.f[i].bits);
            return -1;
        }
    }
    char path[4096];
    size_t len;
    snprintf(path, sizeof path, "%s/%s", dir, vf->l.file);
    const size_t line_bytes = (size_t)vf->l.hex_digits + 1;
    if (jr->number > (double)(VECTOR_MAX_BYTES / line_bytes)) {
        msgf(err, errlen, "%s: files.%s: records = %g; more than a vector file may hold (%zu bytes)", mpath,
             vf->l.file, jr->number, (size_t)VECTOR_MAX_BYTES);
        return -1;
    }
    vf->data = read_all(path, (size_t)jr->number * line_bytes, "bytes the manifest's records allow: extended file",
                        &len, err, errlen);
    if (!vf->data) return -1;
    sha256_ctx h;
    char hex[65];
    sha256_init(&h);
    sha256_update(&h, vf->data, len);
    sha256_hex(&h, hex);
    if (strcmp(hex, js->string) != 0) {
        msgf(err, errlen, "%s: sha256 %s does not match the manifest's %s (altered or truncated file)", path, hex,
             js->string);
        return -1;
    }
    const size_t line = (size_t)vf->l.hex_digits + 1;
    vf->n = (size_t)jr->number;
    for (size_t r = 0; r < vf->n && (r + 1) * line <= len; r++) {
        char *rec = vf->data + r * line;
        const char *nl = memchr(rec, '\n', line);
        if (nl != rec + line - 1) {
            size_t got = nl ? (size_t)(nl - rec) : line;
            msgf(err, errlen, "%s: line %zu: expected %d hex digits and a newline, got %s%zu characters", path, r + 1,
                 vf->l.hex_digits, nl ? "" : "more than ", got - (nl ? 0 : 1));
            return -1;
        }
        rec[line - 1] = '\0';
        if (check_line(path, &vf->l, r + 1, rec, err, errlen) != 0) return -1;
    }
    if (len != vf->n * line) {
        msgf(err, errlen, "%s: %zu bytes, expected %zu records of %zu bytes (%d hex digits and a newline each): %s file",
             path, len, vf->n, line, vf->l.hex_digits, len < vf->n * line ? "truncated" : "extended");
        return -1;
    }
    return 0;
}

static const char *rec(const vfile *vf, size_t r)
{
    return vf->data + r * ((size_t)vf->l.hex_digits + 1);
}

static void unpack(const vfile *vf, size_t r, int64_t *f)
{
    spanfx_vector_unpack(&vf->l, rec(vf, r), f);
}

/* The stream rebuilt from the stimulus files; arrays owned here. */
typedef struct sim_stream {
    spanfx_stream s;
    int64_t *offsets, *xq, *yq, *color_q, *flat_q, *normal_q, *amb, *dif, *spe, *light_q, *half_q, *vlight, *vhalf, *zq;
    int64_t *invw_q;
    uint8_t *shading, *interp;
    int32_t *material, *shin;
    int64_t n_interp;  /* lights whose L and H are interpolated (their channels follow the normal's) */
} sim_stream;

static void sim_stream_free(sim_stream *t)
{
    void *p[] = {t->offsets, t->xq, t->yq, t->color_q, t->flat_q, t->normal_q, t->amb, t->dif, t->spe, t->light_q,
                 t->half_q, t->vlight, t->vhalf, t->zq, t->invw_q, t->shading, t->interp, t->material, t->shin};
    for (size_t k = 0; k < sizeof p / sizeof p[0]; k++) free(p[k]);
}

/* The chip the vectors were made for (manifest "chip"): its colour channels and whether it has a
 * depth unit, which say what each attribute channel of setup_attr_in.hex holds. */
typedef struct sim_chip {
    int color_channels;
    int depth;
} sim_chip;

static int chip_from_json(const json *jc, const char *mpath, sim_chip *chip, char *err, size_t errlen)
{
    const json *n = jc ? json_get(jc, "color_channels") : NULL, *z = jc ? json_get(jc, "depth") : NULL;
    if (!jc || jc->type != JSON_OBJECT || !n || n->type != JSON_NUMBER || (n->number != 1 && n->number != 3) || !z ||
        z->type != JSON_BOOL) {
        msgf(err, errlen, "%s: \"chip\" is missing or malformed; expected {\"color_channels\": 1 or 3, \"depth\": "
             "true or false}", mpath);
        return -1;
    }
    chip->color_channels = (int)n->number;
    chip->depth = z->number != 0;
    return 0;
}

/* Puts boundary code a of channel ch of vertex k of primitive p where the stream keeps it; the
 * channel's meaning follows the primitive's mode and the chip. r: the record's line - 1. */
static int put_attr(sim_stream *t, const sim_chip *chip, int64_t K, int64_t p, int64_t ch, int k, int64_t a,
                    const char *file, size_t r, char *err, size_t errlen)
{
    const int ncol = chip->color_channels;
    /* z rides last: after the colour channels, or after the normal and light vectors */
    const int64_t zch = t->shading[p] == SPANFX_SHADE_PHONG ? 3 + 6 * t->n_interp : ncol;
    const int64_t v = t->offsets[p] + k;
    if (chip->depth && ch == zch) {
        t->zq[v] = a;
    } else if (t->shading[p] != SPANFX_SHADE_PHONG && ch >= ncol) {
        msgf(err, errlen, "%s: line %zu: channel %lld of a %s primitive; this chip has %d colour channel%s%s", file, r + 1, (long long)ch, t->shading[p] == SPANFX_SHADE_FLAT ? "flat" : "Gouraud", ncol, ncol == 1 ? "" : "s", chip->depth ? " and z" : "");
        return -1;
    } else if (t->shading[p] == SPANFX_SHADE_FLAT) {
        /* a grey chip's one channel stands for all three */
        for (int c = (int)ch; c < (ncol == 1 ? 3 : (int)ch + 1); c++) t->flat_q[p * 3 + c] = a;
    } else if (t->shading[p] == SPANFX_SHADE_GOURAUD) {
        for (int c = (int)ch; c < (ncol == 1 ? 3 : (int)ch + 1); c++) t->color_q[v * 3 + c] = a;
    } else if (ch < 3) {
        t->normal_q[v * 3 + ch] = a;
    } else {
        /* channels 3 + 6 i ..: L then H of the i-th interpolated light */
        int64_t i = (ch - 3) / 6, c = (ch - 3) % 6, light = -1;
        for (int64_t l = 0, seen = 0; l < K; l++)
            if (t->interp[l] && seen++ == i) light = l;
        if (light < 0) { msgf(err, errlen, "%s: line %zu: channel %lld; expected a channel of an interpolated light of lights.hex", file, r + 1, (long long)ch); return -1; }
        int64_t *dst = c < 3 ? t->vlight : t->vhalf;
        dst[(v * K + light) * 3 + c % 3] = a;
    }
    return 0;
}

/* 1 when vertex k of primitive p (a record on line r + 1 of `file`) is a polygon's vertex from
 * the fourth on, the ones setup_in.hex leaves to the vertex files; else 0 with a message. */
static int poly_vertex(const sim_stream *t, int64_t P, int64_t p, int64_t k, const char *file, size_t r, char *err,
                       size_t errlen)
{
    if (p >= 0 && p < P && k >= 3 && k < t->offsets[p + 1] - t->offsets[p]) return 1;
    msgf(err, errlen, "%s: line %zu: primitive %lld vertex %lld; expected a polygon of setup_in.hex and one of its "
         "vertices from the fourth on", file, r + 1, (long long)p, (long long)k);
    return 0;
}

static int rebuild(const spanfx_design *d, const vfile *files, const sim_chip *chip, sim_stream *t, char *err,
                   size_t errlen)
{
    const vfile *lights = &files[SPANFX_TR_LIGHT], *mats = &files[SPANFX_TR_MATERIAL];
    const vfile *sin = &files[SPANFX_TR_SETUP_IN], *sattr = &files[SPANFX_TR_SETUP_ATTR_IN];
    const vfile *svert = &files[SPANFX_TR_SETUP_VERTEX_IN], *savert = &files[SPANFX_TR_SETUP_ATTR_VERTEX_IN];
    const int64_t P = (int64_t)sin->n, K = (int64_t)lights->n;
    const int64_t M = (int64_t)mats->n / (K > 0 ? K : 1);
    int64_t f[SPANFX_VF_MAX_FIELDS];
    memset(t, 0, sizeof *t);
    int64_t V = 0;
    for (int64_t p = 0; p < P; p++) {
        unpack(sin, (size_t)p, f);
        if (f[3] < 3 || f[3] > SPANFX_POLY_MAX_VERTS) { msgf(err, errlen, "setup_in.hex: line %lld: primitive %lld has %lld vertices; expected 3 to %d", (long long)p + 1, (long long)f[0], (long long)f[3], SPANFX_POLY_MAX_VERTS); return -1; }
        V += f[3];
    }
    t->offsets = calloc((size_t)P + 1, sizeof(int64_t));
    t->xq = calloc((size_t)V + 1, sizeof(int64_t));
    t->yq = calloc((size_t)V + 1, sizeof(int64_t));
    t->color_q = calloc((size_t)V * 3 + 1, sizeof(int64_t));
    t->normal_q = calloc((size_t)V * 3 + 1, sizeof(int64_t));
    t->flat_q = calloc((size_t)P * 3 + 1, sizeof(int64_t));
    t->zq = calloc((size_t)V + 1, sizeof(int64_t));
    t->invw_q = calloc((size_t)V + 1, sizeof(int64_t));
    t->vlight = calloc((size_t)(V * K * 3) + 1, sizeof(int64_t));
    t->vhalf = calloc((size_t)(V * K * 3) + 1, sizeof(int64_t));
    t->amb = calloc((size_t)M * 3 + 1, sizeof(int64_t));
    t->dif = calloc((size_t)(M * K * 3) + 1, sizeof(int64_t));
    t->spe = calloc((size_t)(M * K * 3) + 1, sizeof(int64_t));
    t->light_q = calloc((size_t)K * 3 + 1, sizeof(int64_t));
    t->half_q = calloc((size_t)K * 3 + 1, sizeof(int64_t));
    t->shading = calloc((size_t)P + 1, 1);
    t->interp = calloc((size_t)K + 1, 1);
    t->material = calloc((size_t)P + 1, sizeof(int32_t));
    t->shin = calloc((size_t)M + 1, sizeof(int32_t));
    if (!t->offsets || !t->xq || !t->yq || !t->color_q || !t->normal_q || !t->flat_q || !t->vlight || !t->vhalf ||
        !t->amb || !t->dif || !t->spe || !t->light_q || !t->half_q || !t->shading || !t->interp || !t->material ||
        !t->shin || !t->zq || !t->invw_q) {
        msgf(err, errlen, "out of memory for %lld primitives", (long long)P);
        return -1;
    }
    for (int64_t k = 0; k < K; k++) {
        unpack(lights, (size_t)k, f);
        if (f[0] != k) { msgf(err, errlen, "lights.hex: line %lld: light %lld; expected light %lld (one record per light, in order)", (long long)k + 1, (long long)f[0], (long long)k); return -1; }
        t->interp[k] = (uint8_t)f[1];
        t->n_interp += t->interp[k] != 0;
        for (int i = 0; i < 3; i++) { t->light_q[k * 3 + i] = f[2 + i]; t->half_q[k * 3 + i] = f[5 + i]; }
    }
    if ((int64_t)mats->n != M * (K > 0 ? K : 1)) {
        msgf(err, errlen, "materials.hex: %zu records; expected a multiple of the %lld lights of lights.hex (one record per material and light)", mats->n, (long long)K);
        return -1;
    }
    for (size_t r = 0; r < mats->n; r++) {
        unpack(mats, r, f);
        const int64_t m = f[0], k = f[1];
        if (m >= M || (K > 0 && k >= K)) { msgf(err, errlen, "materials.hex: line %zu: material %lld light %lld; expected a material below %lld and a light below %lld", r + 1, (long long)m, (long long)k, (long long)M, (long long)K); return -1; }
        t->shin[m] = (int32_t)f[2];
        for (int i = 0; i < 3; i++) {
            t->amb[m * 3 + i] = f[3 + i];
            if (K > 0) {
                t->dif[(m * K + k) * 3 + i] = f[6 + i];
                t->spe[(m * K + k) * 3 + i] = f[9 + i];
            }
        }
    }
    for (int64_t p = 0; p < P; p++) {
        unpack(sin, (size_t)p, f);
        if (f[0] != p) { msgf(err, errlen, "setup_in.hex: line %lld: primitive %lld; expected primitive %lld (one record per primitive, in order)", (long long)p + 1, (long long)f[0], (long long)p); return -1; }
        t->offsets[p + 1] = t->offsets[p] + f[3];
        t->shading[p] = (uint8_t)f[1];
        t->material[p] = (int32_t)f[2];
        for (int k = 0; k < 3; k++) { t->xq[t->offsets[p] + k] = f[4 + 2 * k]; t->yq[t->offsets[p] + k] = f[5 + 2 * k]; }
    }
    /* a polygon's vertices from the fourth on: every one exactly once */
    size_t want = 0;
    for (int64_t p = 0; p < P; p++) want += (size_t)(t->offsets[p + 1] - t->offsets[p] - 3);
    if (svert->n != want) { msgf(err, errlen, "setup_vertex_in.hex: %zu records; setup_in.hex's vertex counts need %zu (one per polygon vertex from the fourth on)", svert->n, want); return -1; }
    for (size_t r = 0; r < svert->n; r++) {
        unpack(svert, r, f);
        const int64_t p = f[0], k = f[1];
        if (!poly_vertex(t, P, p, k, "setup_vertex_in.hex", r, err, errlen)) return -1;
        t->xq[t->offsets[p] + k] = f[2];
        t->yq[t->offsets[p] + k] = f[3];
    }
    for (size_t r = 0; r < sattr->n; r++) {
        unpack(sattr, r, f);
        const int64_t p = f[0], ch = f[1];
        if (p < 0 || p >= P) { msgf(err, errlen, "setup_attr_in.hex: line %zu: primitive %lld; expected a primitive below %lld (the records of setup_in.hex)", r + 1, (long long)p, (long long)P); return -1; }
        for (int k = 0; k < 3; k++)
            if (put_attr(t, chip, K, p, ch, k, f[2 + k], "setup_attr_in.hex", r, err, errlen) != 0) return -1;
    }
    for (size_t r = 0; r < savert->n; r++) {
        unpack(savert, r, f);
        const int64_t p = f[0], ch = f[1], k = f[2];
        if (!poly_vertex(t, P, p, k, "setup_attr_vertex_in.hex", r, err, errlen)) return -1;
        if (put_attr(t, chip, K, p, ch, (int)k, f[3], "setup_attr_vertex_in.hex", r, err, errlen) != 0) return -1;
    }
    /* 1/w of the divided primitives' vertices; the others' (flat) are not read: 1 */
    const vfile *sq = &files[SPANFX_TR_SETUP_INVW_IN];
    for (int64_t v = 0; v < V; v++) t->invw_q[v] = INT64_C(1) << d->persp_frac_bits;
    for (size_t r = 0; r < sq->n; r++) {
        unpack(sq, r, f);
        const int64_t p = f[0], k = f[1];
        if (p < 0 || p >= P || k < 0 || k >= t->offsets[p + 1] - t->offsets[p]) { msgf(err, errlen, "setup_invw_in.hex: line %zu: primitive %lld vertex %lld; expected a primitive of setup_in.hex and one of its vertices", r + 1, (long long)p, (long long)k); return -1; }
        t->invw_q[t->offsets[p] + k] = f[2];
    }
    spanfx_stream *s = &t->s;
    s->n_prims = P;
    s->n_verts = V;
    s->prim_offsets = t->offsets;
    s->prim_shading = t->shading;
    s->xq = t->xq;
    s->yq = t->yq;
    s->color_q = t->color_q;
    s->flat_q = t->flat_q;
    s->normal_q = t->normal_q;
    s->prim_material = t->material;
    s->n_materials = M;
    s->n_lights = K;
    s->mat_ambient_q = t->amb;
    s->mat_diffuse_q = t->dif;
    s->mat_specular_q = t->spe;
    s->mat_shininess = t->shin;
    s->light_q = t->light_q;
    s->half_q = t->half_q;
    s->light_interp = t->interp;
    s->vlight_q = t->vlight;
    s->vhalf_q = t->vhalf;
    s->zq = t->zq;
    s->invw_q = t->invw_q;
    return 0;
}

static void context(const spanfx_vlayout *l, const int64_t *f, char *buf, size_t n)
{
    static const char *const keys[] = {"prim", "row", "x", "ch", "vec", "light", "material", "n", "a", "s"};
    size_t used = 0;
    buf[0] = '\0';
    for (int i = 0; i < l->nfields; i++)
        for (size_t k = 0; k < sizeof keys / sizeof keys[0]; k++)
            if (strcmp(l->f[i].name, keys[k]) == 0 && used < n)
                used += (size_t)snprintf(buf + used, n - used, "%s %lld ", keys[k], (long long)f[i]);
}

static uint64_t field_bits(int64_t v, int bits)
{
    return bits >= 64 ? (uint64_t)v : (uint64_t)v & ((UINT64_C(1) << bits) - 1u);
}

/* Reports the first differing field of record r. */
static int mismatch(const vfile *vf, size_t r, const int64_t *want, const int64_t *got)
{
    char ctx[256];
    context(&vf->l, want, ctx, sizeof ctx);
    for (int i = 0; i < vf->l.nfields; i++) {
        if (want[i] == got[i]) continue;
        const int b = vf->l.f[i].bits;
        printf("spanfx-sim: MISMATCH %s (unit %s) record %zu (line %zu): %sfield %s expected 0x%llx (%lld) actual 0x%llx (%lld)\n",
               vf->l.file, vf->l.unit, r, r + 1, ctx, vf->l.f[i].name, (unsigned long long)field_bits(want[i], b),
               (long long)want[i], (unsigned long long)field_bits(got[i], b), (long long)got[i]);
        return 1;
    }
    return 0;
}

static int compare_trace(const vfile *vf, const spanfx_trace_list *list, int nf)
{
    int64_t want[SPANFX_VF_MAX_FIELDS];
    size_t n = vf->n < list->n ? vf->n : list->n;
    for (size_t r = 0; r < n; r++) {
        const int64_t *got = list->v + r * (size_t)nf;
        unpack(vf, r, want);
        if (mismatch(vf, r, want, got)) return 1;
    }
    if (vf->n != list->n) {
        printf("spanfx-sim: MISMATCH %s (unit %s): %zu records expected, the model produced %zu\n", vf->l.file,
               vf->l.unit, vf->n, list->n);
        return 1;
    }
    return 0;
}

static int compare_unit(spanfx_unit_ctx *u, int which, const vfile *vf)
{
    int64_t want[SPANFX_VF_MAX_FIELDS], got[SPANFX_VF_MAX_FIELDS];
    for (size_t r = 0; r < vf->n; r++) {
        unpack(vf, r, want);
        memcpy(got, want, sizeof want);
        spanfx_unit_eval(u, which, got);
        if (mismatch(vf, r, want, got)) return 1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    const char *dir = NULL;
    int quiet = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            fputs(USAGE, stdout);
            return 0;
        }
        if (strcmp(argv[i], "--quiet") == 0) quiet = 1;
        else if (argv[i][0] == '-' && argv[i][1] != '\0') {
            fprintf(stderr, "spanfx-sim: unknown option '%s' (see --help)\n", argv[i]);
            return 2;
        } else if (!dir) dir = argv[i];
        else return fail2("one directory at a time (see --help)");
    }
    if (!dir) {
        fputs(USAGE, stderr);
        return 2;
    }
    char err[1024], path[4096];
    size_t len;
    snprintf(path, sizeof path, "%s/manifest.json", dir);
    char *text = read_all(path, MANIFEST_MAX_BYTES, "bytes a manifest may have", &len, err, sizeof err);
    if (!text) return fail2(err);
    if (strlen(text) != len) {
        msgf(err, sizeof err, "%s: byte %zu is a NUL character: not valid JSON", path, strlen(text));
        free(text);
        return fail2(err);
    }
    json *man = json_parse(text, err, sizeof err);
    if (!man) {
        /* json.c reports "manifest.json: byte N: what"; give the path, the line and the column */
        size_t at = 0, line = 1, col = 1;
        int used = 0;
        const char *what = err;
        if (sscanf(err, "manifest.json: byte %zu: %n", &at, &used) == 1 && used > 0) {
            what = err + used;
            for (size_t k = 0; k < at && k < len; k++) {
                if (text[k] == '\n') { line++; col = 1; }
                else col++;
            }
        }
        char msg[2048];
        if (used > 0) msgf(msg, sizeof msg, "%s: not valid JSON: line %zu column %zu: %s", path, line, col, what);
        else msgf(msg, sizeof msg, "%s: not valid JSON: %s", path, what);
        free(text);
        return fail2(msg);
    }
    free(text);
    const json *ver = json_get(man, "format_version"), *files = json_get(man, "files");
    const char *bad = NULL;
    char vbuf[64];
    if (man->type != JSON_OBJECT) bad = "the manifest is not a JSON object; expected an object with format_version, design and files";
    else if (!ver) bad = "\"format_version\" is missing; expected 2";
    else if (ver->type != JSON_NUMBER || ver->number != FORMAT_VERSION) {
        if (ver->type == JSON_NUMBER) snprintf(vbuf, sizeof vbuf, "%g", ver->number);
        else snprintf(vbuf, sizeof vbuf, "not a number");
        msgf(err, sizeof err, "\"format_version\" is %s; expected 2 (this model reads format 2)", vbuf);
        bad = err;
    } else if (!files || files->type != JSON_OBJECT)
        bad = files ? "\"files\" is not an object; expected an object with an entry per vector file"
                    : "\"files\" is missing; expected an object with an entry per vector file";
    if (bad) {
        char msg[2048];
        msgf(msg, sizeof msg, "%s: %s", path, bad);
        json_free(man);
        return fail2(msg);
    }
    spanfx_design d;
    sim_chip chip;
    if (design_from_json(json_get(man, "design"), path, &d, err, sizeof err) != 0 ||
        chip_from_json(json_get(man, "chip"), path, &chip, err, sizeof err) != 0) {
        json_free(man);
        return fail2(err);
    }
    vfile vf[SPANFX_VF_COUNT];
    memset(vf, 0, sizeof vf);
    int rc = 0;
    size_t total = 0;
    for (int k = 0; k < SPANFX_VF_COUNT && rc == 0; k++) {
        spanfx_vector_layout(&d, k, &vf[k].l);
        if (load_vfile(dir, path, files, &vf[k], k, d.interp == SPANFX_INTERP_AFFINE, err, sizeof err) != 0)
            rc = fail2(err);
        total += vf[k].n;
    }
    json_free(man);
    sim_stream st;
    memset(&st, 0, sizeof st);
    if (rc == 0 && rebuild(&d, vf, &chip, &st, err, sizeof err) != 0) {
        char msg[2048];
        msgf(msg, sizeof msg, "%s/%s", dir, err);
        rc = fail2(msg);
    }
    if (rc == 0) {
        /* the rebuilt stream must need the chip the manifest names */
        int sum[5];
        spanfx_chip_summary(&d, &st.s, sum);
        if (sum[1] != chip.color_channels || sum[3] != chip.depth) {
            msgf(err, sizeof err, "%s: \"chip\" has %d colour channel%s and %s depth unit, but the stream of these "
                 "vectors needs %d and %s", path, chip.color_channels, chip.color_channels == 1 ? "" : "s",
                 chip.depth ? "a" : "no", sum[1], sum[3] ? "one" : "none");
            rc = fail2(err);
        }
    }
    if (rc == 0) {
        const int64_t npix = (int64_t)d.width * d.height;
        uint16_t *rgb = malloc((size_t)npix * 3 * sizeof *rgb);
        int32_t *ids = malloc((size_t)npix * sizeof *ids);
        spanfx_trace tr;
        spanfx_trace_init(&tr);
        spanfx_counters c;
        if (!rgb || !ids) rc = fail2("out of memory for the frame");
        else if (spanfx_engine_run(&d, &st.s, rgb, ids, &c, &tr, NULL, err, sizeof err) != 0) rc = fail2(err);
        else if (tr.failed) rc = fail2("out of memory for the trace");
        for (int k = 0; k < SPANFX_TR_KINDS && rc == 0; k++)
            rc = compare_trace(&vf[k], &tr.list[k], spanfx_trace_fields(k));
        spanfx_unit_ctx *u = malloc(sizeof *u);
        if (rc == 0 && !u) rc = fail2("out of memory");
        if (rc == 0) spanfx_unit_ctx_init(u, &d);
        for (int k = SPANFX_VF_RECIP; k < SPANFX_VF_COUNT && rc == 0; k++) rc = compare_unit(u, k, &vf[k]);
        free(u);
        spanfx_trace_free(&tr);
        free(rgb);
        free(ids);
    }
    sim_stream_free(&st);
    for (int k = 0; k < SPANFX_VF_COUNT; k++) free(vf[k].data);
    if (rc == 0 && !quiet) printf("spanfx-sim: %s: %d files, %zu records, all match\n", dir, SPANFX_VF_COUNT, total);
    return rc;
}
