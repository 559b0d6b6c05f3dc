/* vectors.h: golden test vectors: record layouts, $readmemh files, and their replay.
 *
 * A vector directory holds one hex file per unit boundary (the trace kinds of
 * rtl_model/trace.h) and per unit-level test (reciprocal, normaliser, specular power), plus
 * manifest.json. Each record is its fields concatenated most significant first at the widths
 * below (derived from the design point), signed fields in two's complement, zero-padded at the
 * top to whole hex digits; one record per line (docs/vectors.md is the reference).
 *
 * The layout functions are the single description of the formats: the writer, the replay tool
 * spanfx-sim and the manifest (through the harness) all use them.
 */
#ifndef SPANFX_VECTORS_H
#define SPANFX_VECTORS_H

#include <stddef.h>
#include <stdint.h>

#include "spanfx.h"

/* Vector files: the trace kinds first (SPANFX_TR_*), then the unit-level files. */
enum {
    SPANFX_VF_RECIP = SPANFX_TR_KINDS, /* a, mant, shift */
    SPANFX_VF_NORM_RSQRT,              /* S, mant, e: normaliser 1/sqrt stage (not for exact) */
    SPANFX_VF_NORM_VEC,                /* nx, ny, nz, ux, uy, uz, zero: the whole normaliser */
    SPANFX_VF_POWER,                   /* n, x, y */
    SPANFX_VF_PERSP,                   /* aq, q, a: the perspective divider (interp perspective) */
    SPANFX_VF_COUNT
};

#define SPANFX_VF_MAX_FIELDS 16
#define SPANFX_VF_MAX_DIGITS 128

typedef struct spanfx_vfield {
    const char *name;
    int bits;
    int is_signed;
    char q[24];        /* Q format or kind of value, e.g. "sQ6.24", "index", "code" */
} spanfx_vfield;

typedef struct spanfx_vlayout {
    const char *file;  /* file name, e.g. "span_dda.hex" */
    const char *unit;  /* unit boundary it belongs to, e.g. "span_dda" */
    const char *desc;
    int nfields;
    spanfx_vfield f[SPANFX_VF_MAX_FIELDS];
    int record_bits;
    int hex_digits;
} spanfx_vlayout;

/* Layout of vector file `which` (0 .. SPANFX_VF_COUNT-1) under design d. */
void spanfx_vector_layout(const spanfx_design *d, int which, spanfx_vlayout *l);

/* Packs one record into line (hex_digits characters and a NUL). Returns -1 when a value does
 * not fit its field (a model or layout error). */
int spanfx_vector_pack(const spanfx_vlayout *l, const int64_t *fields, char *line);

/* Unpacks a line (exactly hex_digits hex characters) into fields, sign-extending signed ones.
 * Returns -1 for a malformed line. */
int spanfx_vector_unpack(const spanfx_vlayout *l, const char *line, int64_t *fields);

/* Runs the model on the stream with a trace and writes every vector file into dir (which must
 * exist). The unit-level stimulus is drawn from `seed` at `level` (vectors_units.h: level 1
 * small, level 2 thorough); `shininess` lists the exponents for the power-unit vectors. Returns
 * 0, or -1 with a message. */
int spanfx_vectors_write(const spanfx_design *d, const spanfx_stream *s, const char *dir, uint64_t seed, int level,
                         const int32_t *shininess, int n_shininess, char *err, size_t errlen);

/* The layouts for the harness (strings are static). */
int spanfx_vector_file_count(void);
int spanfx_vector_file_info(const spanfx_design *d, int which, const char **file, const char **unit,
                            const char **desc, int *nfields, int *record_bits, int *hex_digits);
int spanfx_vector_field_info(const spanfx_design *d, int which, int i, const char **name, int *bits, int *is_signed,
                             char *q, size_t qlen);

#endif
