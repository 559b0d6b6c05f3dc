/* vectors.c: vector layouts, packing, and the vector writer (contract in vectors.h). */
#include "vectors.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../rtl_model/normalise.h"
#include "../rtl_model/power.h"
#include "../rtl_model/presence.h"
#include "../rtl_model/recip.h"
#include "../rtl_model/trace.h"
#include "vectors_units.h"

static void field(spanfx_vlayout *l, const char *name, int bits, int is_signed, const char *q)
{
    spanfx_vfield *f = &l->f[l->nfields++];
    f->name = name;
    f->bits = bits;
    f->is_signed = is_signed;
    snprintf(f->q, sizeof f->q, "%s", q);
}

static void qname(char *buf, size_t n, int is_signed, int ib, int fb)
{
    snprintf(buf, n, "%cQ%d.%d", is_signed ? 's' : 'u', ib, fb);
}

void spanfx_vector_layout(const spanfx_design *d, int which, spanfx_vlayout *l)
{
    memset(l, 0, sizeof *l);
    const int ci = spanfx_coord_int_bits(d), sp = d->subpixel_bits;
    const int wc = 1 + ci + sp;
    const int colw = d->color_int_bits + d->color_frac_bits;
    const int wcol = 1 + d->dda_int_bits + d->dda_frac_bits, wnrm = 1 + d->normal_dda_int_bits + d->normal_dda_frac_bits;
    const int wmax = wcol > wnrm ? wcol : wnrm;
    const int attrw0 = (colw + 1 > 2 + d->normal_frac_bits) ? colw + 1 : 2 + d->normal_frac_bits;
    /* with a possible depth unit the last channel of a primitive carries its z codes uQ0.db */
    const int db = spanfx_depth_bits(d);
    const int attrw = d->depth_test != SPANFX_DEPTH_OFF && db + 1 > attrw0 ? db + 1 : attrw0;
    const int wu = 2 + d->unit_frac_bits;
    char qc[24], qcol[24], qn[24], qu[24], qreg[24];
    qname(qc, sizeof qc, 1, ci, sp);
    qname(qcol, sizeof qcol, 0, d->color_int_bits, d->color_frac_bits);
    qname(qn, sizeof qn, 1, d->normal_dda_int_bits, d->normal_dda_frac_bits);
    qname(qu, sizeof qu, 1, 1, d->unit_frac_bits);
    snprintf(qreg, sizeof qreg, "register (w bits)");
    switch (which) {
    case SPANFX_TR_LIGHT:
        l->file = "lights.hex"; l->unit = "frame";
        l->desc = "per light: frame-constant unit L and H, and whether L and H are interpolated per vertex instead";
        field(l, "light", 8, 0, "index"); field(l, "interp", 1, 0, "flag");
        field(l, "lx", wu, 1, qu); field(l, "ly", wu, 1, qu); field(l, "lz", wu, 1, qu);
        field(l, "hx", wu, 1, qu); field(l, "hy", wu, 1, qu); field(l, "hz", wu, 1, qu);
        break;
    case SPANFX_TR_MATERIAL:
        l->file = "materials.hex"; l->unit = "frame";
        l->desc = "per material and light: shininess, ambient, diffuse and specular colours (premultiplied by the lights)";
        field(l, "material", 16, 0, "index"); field(l, "light", 8, 0, "index"); field(l, "shininess", 12, 0, "integer");
        field(l, "amb_r", colw, 0, qcol); field(l, "amb_g", colw, 0, qcol); field(l, "amb_b", colw, 0, qcol);
        field(l, "dif_r", colw, 0, qcol); field(l, "dif_g", colw, 0, qcol); field(l, "dif_b", colw, 0, qcol);
        field(l, "spe_r", colw, 0, qcol); field(l, "spe_g", colw, 0, qcol); field(l, "spe_b", colw, 0, qcol);
        break;
    case SPANFX_TR_SETUP_IN:
        l->file = "setup_in.hex"; l->unit = "setup";
        l->desc = "per primitive: shading mode (0 flat, 1 Gouraud, 2 Phong), material, vertex count (3, or a convex polygon's), the first three vertex positions";
        field(l, "prim", 24, 0, "index"); field(l, "mode", 2, 0, "enum"); field(l, "material", 16, 0, "index");
        field(l, "verts", 5, 0, "integer");
        field(l, "x0", wc, 1, qc); field(l, "y0", wc, 1, qc); field(l, "x1", wc, 1, qc); field(l, "y1", wc, 1, qc);
        field(l, "x2", wc, 1, qc); field(l, "y2", wc, 1, qc);
        break;
    case SPANFX_TR_SETUP_ATTR_IN:
        l->file = "setup_attr_in.hex"; l->unit = "setup";
        l->desc = "per primitive and channel: the three vertices' boundary codes (colour uQ, or normal and light vectors sQ1.normal_frac_bits; flat: the flat colour three times; with a depth unit the last channel is z uQ0.depth_bits)";
        field(l, "prim", 24, 0, "index"); field(l, "ch", 8, 0, "index");
        field(l, "a0", attrw, 1, "code"); field(l, "a1", attrw, 1, "code"); field(l, "a2", attrw, 1, "code");
        break;
    case SPANFX_TR_SETUP_VERTEX_IN:
        l->file = "setup_vertex_in.hex"; l->unit = "setup";
        l->desc = "per polygon vertex from the fourth on: its position";
        field(l, "prim", 24, 0, "index"); field(l, "k", 5, 0, "index"); field(l, "x", wc, 1, qc); field(l, "y", wc, 1, qc);
        break;
    case SPANFX_TR_SETUP_ATTR_VERTEX_IN:
        l->file = "setup_attr_vertex_in.hex"; l->unit = "setup";
        l->desc = "per polygon channel and vertex from the fourth on: its boundary code (as setup_attr_in.hex)";
        field(l, "prim", 24, 0, "index"); field(l, "ch", 8, 0, "index"); field(l, "k", 5, 0, "index");
        field(l, "a", attrw, 1, "code");
        break;
    case SPANFX_TR_POLY_EDGE:
        l->file = "poly_edge.hex"; l->unit = "setup";
        l->desc = "per edge of a polygon's left (0) and right (1) chain, top to bottom: the scanline rows it covers [row_top, row_end)";
        field(l, "prim", 24, 0, "index"); field(l, "side", 1, 0, "flag"); field(l, "index", 5, 0, "index");
        field(l, "row_top", ci + 2, 1, "row"); field(l, "row_end", ci + 2, 1, "row");
        break;
    case SPANFX_TR_POLY_EDGE_ATTR:
        l->file = "poly_edge_attr.hex"; l->unit = "setup";
        l->desc = "per polygon edge and channel: the attribute at its top vertex and its step per scanline, in the channel's accumulator format";
        field(l, "prim", 24, 0, "index"); field(l, "side", 1, 0, "flag"); field(l, "index", 5, 0, "index");
        field(l, "ch", 8, 0, "index"); field(l, "fa", wmax, 1, qreg); field(l, "gy", wmax, 1, qreg);
        break;
    case SPANFX_TR_POLY_SPAN:
        l->file = "poly_span.hex"; l->unit = "edge_walk";
        l->desc = "per polygon span and channel: the left and right edge values at the scanline and the span gradient (one division per span)";
        field(l, "prim", 24, 0, "index"); field(l, "row", 16, 0, "row"); field(l, "ch", 8, 0, "index");
        field(l, "fl", wmax, 1, qreg); field(l, "fr", wmax, 1, qreg); field(l, "g", wmax, 1, qreg);
        break;
    case SPANFX_TR_SETUP_OUT:
        l->file = "setup_out.hex"; l->unit = "setup";
        l->desc = "per primitive: valid (non-zero area), long edge on the left, scanline rows: top, middle, end (exclusive); a polygon: valid, 0, top, top, end";
        field(l, "prim", 24, 0, "index"); field(l, "valid", 1, 0, "flag"); field(l, "long_left", 1, 0, "flag");
        field(l, "row_top", ci + 2, 1, "row"); field(l, "row_mid", ci + 2, 1, "row"); field(l, "row_end", ci + 2, 1, "row");
        break;
    case SPANFX_TR_SETUP_ATTR_OUT:
        l->file = "setup_attr_out.hex"; l->unit = "setup";
        l->desc = "per valid primitive and channel: plane origin value and gradients per pixel, in the channel's accumulator format";
        field(l, "prim", 24, 0, "index"); field(l, "ch", 8, 0, "index");
        field(l, "c0", wmax, 1, qreg); field(l, "gx", wmax, 1, qreg); field(l, "gy", wmax, 1, qreg);
        break;
    case SPANFX_TR_EDGE:
        l->file = "edge_walk.hex"; l->unit = "edge_walk";
        l->desc = "per walked scanline: first covered column and end column (exclusive), before clipping to the screen";
        field(l, "prim", 24, 0, "index"); field(l, "row", 16, 0, "row");
        field(l, "i_left", ci + 2, 1, "column"); field(l, "i_right", ci + 2, 1, "column");
        break;
    case SPANFX_TR_EDGE_ATTR:
        l->file = "edge_walk_attr.hex"; l->unit = "edge_walk";
        l->desc = "per walked scanline and channel: the start value at i_left (a triangle's left edge value; a polygon's span start, on scanlines with a span)";
        field(l, "prim", 24, 0, "index"); field(l, "row", 16, 0, "row"); field(l, "ch", 8, 0, "index");
        field(l, "value", wmax, 1, qreg);
        break;
    case SPANFX_TR_SPAN_IN:
        l->file = "span_dda_in.hex"; l->unit = "span_dda";
        l->desc = "per non-empty span and channel: first pixel after clipping, pixel count, register width, start value and step";
        field(l, "prim", 24, 0, "index"); field(l, "row", 16, 0, "row"); field(l, "x0", 16, 0, "column");
        field(l, "count", 16, 0, "pixels"); field(l, "ch", 8, 0, "index"); field(l, "w", 8, 0, "bits");
        field(l, "start", wmax, 1, qreg); field(l, "step", wmax, 1, qreg);
        break;
    case SPANFX_TR_SPAN:
        l->file = "span_dda.hex"; l->unit = "span_dda";
        l->desc = "per pixel and channel (channel-major within a span): the accumulator register";
        field(l, "prim", 24, 0, "index"); field(l, "row", 16, 0, "row"); field(l, "x", 16, 0, "column");
        field(l, "ch", 8, 0, "index"); field(l, "value", wmax, 1, qreg);
        break;
    case SPANFX_TR_NORM_IN:
        l->file = "normalise_in.hex"; l->unit = "normalise";
        l->desc = "per Phong pixel and vector (0 normal, then L and H of each interpolated light): the interpolated vector";
        field(l, "prim", 24, 0, "index"); field(l, "row", 16, 0, "row"); field(l, "x", 16, 0, "column");
        field(l, "vec", 8, 0, "index");
        field(l, "nx", wnrm, 1, qn); field(l, "ny", wnrm, 1, qn); field(l, "nz", wnrm, 1, qn);
        break;
    case SPANFX_TR_NORM_OUT:
        l->file = "normalise_out.hex"; l->unit = "normalise";
        l->desc = "per Phong pixel and vector: the normalised vector; zero = 1 for the degenerate output";
        field(l, "prim", 24, 0, "index"); field(l, "row", 16, 0, "row"); field(l, "x", 16, 0, "column");
        field(l, "vec", 8, 0, "index");
        field(l, "ux", wu, 1, qu); field(l, "uy", wu, 1, qu); field(l, "uz", wu, 1, qu); field(l, "zero", 1, 0, "flag");
        break;
    case SPANFX_TR_SHADE_IN: {
        l->file = "shader_in.hex"; l->unit = "shader";
        l->desc = "per Phong pixel: material and normalised normal";
        field(l, "prim", 24, 0, "index"); field(l, "row", 16, 0, "row"); field(l, "x", 16, 0, "column");
        field(l, "material", 16, 0, "index");
        field(l, "nx", wu, 1, qu); field(l, "ny", wu, 1, qu); field(l, "nz", wu, 1, qu);
        break;
    }
    case SPANFX_TR_SHADE_OUT: {
        char qs[24];
        qname(qs, sizeof qs, 1, 2, d->shade_frac_bits);
        l->file = "shader_out.hex"; l->unit = "shader";
        l->desc = "per Phong pixel: the colour sum before the output quantiser";
        field(l, "prim", 24, 0, "index"); field(l, "row", 16, 0, "row"); field(l, "x", 16, 0, "column");
        field(l, "r", 3 + d->shade_frac_bits, 1, qs); field(l, "g", 3 + d->shade_frac_bits, 1, qs);
        field(l, "b", 3 + d->shade_frac_bits, 1, qs);
        break;
    }
    case SPANFX_TR_DEPTH: {
        char qz[24];
        qname(qz, sizeof qz, 0, 0, db);
        l->file = "depth.hex"; l->unit = "depth";
        l->desc = "per fragment reaching the depth unit: its z rounded to the buffer format, the buffer's code before "
                  "(-1 or 2^depth_bits: cleared), and whether it passed depth_func and was written";
        field(l, "prim", 24, 0, "index"); field(l, "row", 16, 0, "row"); field(l, "x", 16, 0, "column");
        field(l, "z", db, 0, qz); field(l, "old", db + 2, 1, "code or clear"); field(l, "pass", 1, 0, "flag");
        break;
    }
    case SPANFX_TR_PIXEL: {
        char qo[24];
        qname(qo, sizeof qo, 0, 0, d->out_bits);
        l->file = "pixels.hex"; l->unit = "output";
        l->desc = "per pixel write, in order (overdraw included; with a depth unit, the fragments that pass): the output codes";
        field(l, "prim", 24, 0, "index"); field(l, "row", 16, 0, "row"); field(l, "x", 16, 0, "column");
        field(l, "r", d->out_bits, 0, qo); field(l, "g", d->out_bits, 0, qo); field(l, "b", d->out_bits, 0, qo);
        break;
    }
    case SPANFX_TR_SETUP_INVW_IN: {
        char qq[24];
        qname(qq, sizeof qq, 0, 1, d->persp_frac_bits);
        l->file = "setup_invw_in.hex"; l->unit = "setup";
        l->desc = "per vertex of an interpolated primitive, interp = perspective: 1/w over the largest of its primitive's, "
                  "codes 1 to 2^persp_frac_bits (empty for an affine design)";
        field(l, "prim", 24, 0, "index"); field(l, "k", 5, 0, "index"); field(l, "q", d->persp_frac_bits + 1, 0, qq);
        break;
    }
    case SPANFX_TR_PERSP:
        l->file = "persp.hex"; l->unit = "persp";
        l->desc = "per pixel and attribute channel (channel-major within a span), interp = perspective: the span DDA's a q "
                  "and q, and the divider's a, in the channel's accumulator format (empty for an affine design)";
        field(l, "prim", 24, 0, "index"); field(l, "row", 16, 0, "row"); field(l, "x", 16, 0, "column");
        field(l, "ch", 8, 0, "index"); field(l, "aq", wmax, 1, qreg); field(l, "q", wmax, 1, qreg);
        field(l, "a", wmax, 1, qreg);
        break;
    case SPANFX_VF_PERSP: {
        char qa[24];
        qname(qa, sizeof qa, 1, d->dda_int_bits, d->dda_frac_bits);
        l->file = "unit_persp.hex"; l->unit = "persp";
        l->desc = "perspective divider in the colour accumulators: a q, q > 0, and a = a q / q by persp_method (subdivide: "
                  "its exact points' divider); empty for an affine design";
        field(l, "aq", wcol, 1, qa); field(l, "q", wcol, 1, qa); field(l, "a", wcol, 1, qa);
        break;
    }
    case SPANFX_VF_RECIP: {
        char qr[24];
        qname(qr, sizeof qr, 0, 1, d->recip_frac_bits);
        l->file = "unit_recip.hex"; l->unit = "recip";
        l->desc = "reciprocal unit: input a (doubled area), mantissa of 1/a and shift: 1/a ~ mant 2^-shift";
        field(l, "a", 62, 0, "integer"); field(l, "mant", d->recip_frac_bits + 1, 0, qr); field(l, "shift", 8, 0, "integer");
        break;
    }
    case SPANFX_VF_NORM_RSQRT: {
        char qs[24], qr[24];
        qname(qs, sizeof qs, 0, 2, d->norm_sq_frac_bits);
        qname(qr, sizeof qr, 0, 1, d->norm_frac_bits);
        l->file = "unit_norm_rsqrt.hex"; l->unit = "normalise";
        l->desc = "normaliser 1/sqrt stage: squared length S, mantissa and exponent: r = mant 2^-frac 2^e";
        field(l, "s", d->norm_sq_frac_bits + 2, 0, qs); field(l, "mant", d->norm_frac_bits + 2, 0, qr);
        field(l, "e", 8, 1, "integer");
        break;
    }
    case SPANFX_VF_NORM_VEC:
        l->file = "unit_norm_vec.hex"; l->unit = "normalise";
        l->desc = "whole normaliser: input vector, normalised vector, zero flag";
        field(l, "nx", wnrm, 1, qn); field(l, "ny", wnrm, 1, qn); field(l, "nz", wnrm, 1, qn);
        field(l, "ux", wu, 1, qu); field(l, "uy", wu, 1, qu); field(l, "uz", wu, 1, qu); field(l, "zero", 1, 0, "flag");
        break;
    case SPANFX_VF_POWER: {
        char qp[24];
        qname(qp, sizeof qp, 0, 1, d->power_frac_bits);
        l->file = "unit_power.hex"; l->unit = "power";
        l->desc = "specular power unit: exponent n, input x, output x^n";
        field(l, "n", 12, 0, "integer"); field(l, "x", d->power_frac_bits + 1, 0, qp);
        field(l, "y", d->power_frac_bits + 1, 0, qp);
        break;
    }
    default: break;
    }
    for (int i = 0; i < l->nfields; i++) l->record_bits += l->f[i].bits;
    l->hex_digits = (l->record_bits + 3) / 4;
}

int spanfx_vector_pack(const spanfx_vlayout *l, const int64_t *fields, char *line)
{
    /* nibbles of the record, least significant first */
    unsigned char nib[SPANFX_VF_MAX_DIGITS];
    memset(nib, 0, sizeof nib);
    int pos = 0;
    for (int i = l->nfields - 1; i >= 0; i--) {
        const spanfx_vfield *f = &l->f[i];
        const int64_t v = fields[i];
        if (f->is_signed) {
            int64_t lim = INT64_C(1) << (f->bits - 1);
            if (v < -lim || v >= lim) return -1;
        } else if (v < 0 || (f->bits < 63 && v >= (INT64_C(1) << f->bits))) {
            return -1;
        }
        uint64_t u = (uint64_t)v;
        for (int b = 0; b < f->bits; b++, pos++)
            if ((u >> b) & 1u) nib[pos / 4] |= (unsigned char)(1u << (pos % 4));
    }
    for (int k = 0; k < l->hex_digits; k++) line[k] = "0123456789abcdef"[nib[l->hex_digits - 1 - k]];
    line[l->hex_digits] = '\0';
    return 0;
}

int spanfx_vector_unpack(const spanfx_vlayout *l, const char *line, int64_t *fields)
{
    unsigned char nib[SPANFX_VF_MAX_DIGITS];
    for (int k = 0; k < l->hex_digits; k++) {
        char ch = line[k];
        int v = ch >= '0' && ch <= '9' ? ch - '0' : ch >= 'a' && ch <= 'f' ? ch - 'a' + 10 : ch >= 'A' && ch <= 'F' ? ch - 'A' + 10 : -1;
        if (v < 0) return -1;
        nib[l->hex_digits - 1 - k] = (unsigned char)v;
    }
    if (line[l->hex_digits] != '\0') return -1;
    int pos = 0;
    for (int i = l->nfields - 1; i >= 0; i--) {
        const spanfx_vfield *f = &l->f[i];
        uint64_t u = 0;
        for (int b = 0; b < f->bits; b++, pos++)
            if ((nib[pos / 4] >> (pos % 4)) & 1u) u |= UINT64_C(1) << b;
        fields[i] = f->is_signed ? fx_wrap_bits(u, f->bits, 1) : (int64_t)u;
    }
    /* padding bits above the record must be zero */
    for (; pos < 4 * l->hex_digits; pos++)
        if ((nib[pos / 4] >> (pos % 4)) & 1u) return -1;
    return 0;
}

static int write_records(const char *dir, const spanfx_vlayout *l, const int64_t *v, size_t n, int nf, char *err,
                         size_t errlen)
{
    char path[4096], line[SPANFX_VF_MAX_DIGITS + 2];
    snprintf(path, sizeof path, "%s/%s", dir, l->file);
    FILE *f = fopen(path, "w");
    if (!f) {
        snprintf(err, errlen, "cannot write %s: %s", path, strerror(errno));
        return -1;
    }
    for (size_t r = 0; r < n; r++) {
        if (spanfx_vector_pack(l, v + r * (size_t)nf, line) != 0) {
            fclose(f);
            snprintf(err, errlen, "record %zu of %s does not fit its layout", r, l->file);
            return -1;
        }
        fputs(line, f);
        fputc('\n', f);
    }
    if (fclose(f) != 0) {
        snprintf(err, errlen, "error writing %s", path);
        return -1;
    }
    return 0;
}

int spanfx_vectors_write(const spanfx_design *d, const spanfx_stream *s, const char *dir, uint64_t seed, int level,
                         const int32_t *shininess, int n_shininess, char *err, size_t errlen)
{
    const int64_t npix = (int64_t)d->width * d->height;
    uint16_t *rgb = malloc((size_t)npix * 3 * sizeof *rgb);
    int32_t *ids = malloc((size_t)npix * sizeof *ids);
    spanfx_trace tr;
    spanfx_trace_init(&tr);
    spanfx_counters c;
    int rc = -1;
    if (!rgb || !ids) {
        snprintf(err, errlen, "out of memory for a %dx%d frame", d->width, d->height);
        goto done;
    }
    if (spanfx_engine_run(d, s, rgb, ids, &c, &tr, NULL, err, errlen) != 0) goto done;
    if (tr.failed) {
        snprintf(err, errlen, "out of memory for the trace");
        goto done;
    }
    for (int k = 0; k < SPANFX_TR_KINDS; k++) {
        spanfx_vlayout l;
        spanfx_vector_layout(d, k, &l);
        if (write_records(dir, &l, tr.list[k].v, tr.list[k].n, spanfx_trace_fields(k), err, errlen) != 0) goto done;
    }
    for (int k = SPANFX_VF_RECIP; k < SPANFX_VF_COUNT; k++) {
        spanfx_vlayout l;
        spanfx_vector_layout(d, k, &l);
        int64_t *v = NULL;
        size_t n = 0;
        if (spanfx_unit_vectors(d, k, seed, level, shininess, n_shininess, &v, &n, err, errlen) != 0) goto done;
        int w = write_records(dir, &l, v, n, l.nfields, err, errlen);
        free(v);
        if (w != 0) goto done;
    }
    rc = 0;
done:
    spanfx_trace_free(&tr);
    free(rgb);
    free(ids);
    return rc;
}

int spanfx_vector_file_count(void) { return SPANFX_VF_COUNT; }

int spanfx_vector_file_info(const spanfx_design *d, int which, const char **file, const char **unit,
                            const char **desc, int *nfields, int *record_bits, int *hex_digits)
{
    if (which < 0 || which >= SPANFX_VF_COUNT) return -1;
    spanfx_vlayout l;
    spanfx_vector_layout(d, which, &l);
    *file = l.file;
    *unit = l.unit;
    *desc = l.desc;
    *nfields = l.nfields;
    *record_bits = l.record_bits;
    *hex_digits = l.hex_digits;
    return 0;
}

int spanfx_vector_field_info(const spanfx_design *d, int which, int i, const char **name, int *bits, int *is_signed,
                             char *q, size_t qlen)
{
    if (which < 0 || which >= SPANFX_VF_COUNT) return -1;
    spanfx_vlayout l;
    spanfx_vector_layout(d, which, &l);
    if (i < 0 || i >= l.nfields) return -1;
    *name = l.f[i].name;
    *bits = l.f[i].bits;
    *is_signed = l.f[i].is_signed;
    snprintf(q, qlen, "%s", l.f[i].q);
    return 0;
}
