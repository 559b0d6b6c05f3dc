/* depth.h: the depth unit: z-buffer visibility (present when presence.h says so).
 *
 * Input: per fragment its z accumulator, the primitive's last attribute channel, in the
 * primitive's accumulator format (reg_frac fraction bits: dda_frac_bits, or normal_dda_frac_bits
 * on Phong primitives). Output: z rounded to nearest even to the buffer format
 * uQ0.(spanfx_depth_bits), saturating (counted in sat[depth]), compared with the buffer by
 * depth_func (less, lequal, greater, gequal, always); a passing fragment's code replaces the
 * buffer's. The buffer is cleared beyond every code (2^depth_bits for less and lequal, -1 for
 * greater and gequal), so the first fragment on a pixel passes. The engine writes the passing
 * fragments' colours and primitive. The z-buffer memory, like the framebuffer, is outside the
 * chip (area.h counts the unit's adders, registers and comparator only).
 *
 * Error: z carries the boundary rounding 2^-(depth_bits+1), the interpolation error of its
 * channel and the buffer rounding, so two surfaces within about one buffer LSB of each other may
 * resolve differently from the reference's exact z: those pixels are counted apart from the
 * shading error (primitive_mismatch_pixels; tests/test_depth.py bounds them and checks the image
 * is independent of stream order and equal to the reference's visibility elsewhere).
 *
 * Cycles: one fragment per clock per lane, SPANFX_DEPTH_DEPTH pipeline stages (cycles.h).
 */
#ifndef SPANFX_DEPTH_H
#define SPANFX_DEPTH_H

#include <stdint.h>

#include "design.h"

typedef struct spanfx_depth_unit {
    int32_t *zbuf;     /* width x rows codes 0..2^24, or the clear values; owned */
    int64_t width;
    int bits;          /* spanfx_depth_bits */
    int func;          /* depth_func */
    int64_t row0;      /* the frame row of the buffer's first: a buffer may hold one band of rows */
    int kernel;        /* 1: spanfx_depth_write_segs tests eight fragments at a time (depth256.h) */
} spanfx_depth_unit;

/* Allocates and clears the buffer for the design's frame. 0, or -1 when memory runs out. */
int spanfx_depth_init(spanfx_depth_unit *u, const spanfx_design *d);

/* Allocates a buffer of `rows` rows (row0 = 0) without clearing it. */
int spanfx_depth_alloc(spanfx_depth_unit *u, const spanfx_design *d, int64_t rows);

/* The unit on the caller's buffer zbuf (row0 = 0), not cleared and not the unit's to free: the
 * engine keeps a band of rows per thread, set to each band in turn (row0) and cleared for it. */
void spanfx_depth_on(spanfx_depth_unit *u, const spanfx_design *d, int32_t *zbuf);

/* Clears frame rows [j0, j1), which the buffer holds. */
void spanfx_depth_clear(const spanfx_depth_unit *u, int64_t j0, int64_t j1);

/* Clears columns [i0, i1) of frame rows [j0, j1), which the buffer holds. */
void spanfx_depth_clear_cols(const spanfx_depth_unit *u, int64_t j0, int64_t j1, int64_t i0, int64_t i1);

void spanfx_depth_free(spanfx_depth_unit *u);

/* Tests the m fragments of row j from column i0 with z accumulators z (reg_frac fraction bits):
 * zc[k] gets each z code, old[k] the buffer's code before, pass[k] the outcome; the buffer keeps
 * the passing codes. Returns the number that passed; saturations add to *sat. */
int64_t spanfx_depth_run(const spanfx_depth_unit *u, const int64_t *z, int reg_frac, int64_t m, int64_t j, int64_t i0,
                         int64_t *zc, int64_t *old, uint8_t *pass, uint64_t *sat);

/* The compare of depth_func `func` (0 less .. 4 always): does code c pass the buffer's o? */
static inline int spanfx_depth_pass(int func, int64_t c, int64_t o)
{
    return func == 0 ? c < o : func == 1 ? c <= o : func == 2 ? c > o : func == 3 ? c >= o : 1;
}

/* spanfx_depth_run and the engine's writes in one pass, for frames without a trace: the m
 * fragments of row j from column i0 are tested, and each passing one writes its three colour
 * codes (codes[3k..3k+2]) to rgb[3k..] and prim to ids[k] (rgb and ids at pixel (i0, j) of the
 * frame). Returns the number that passed; saturations add to *sat. The outcome, buffer, frame
 * and count, is spanfx_depth_run's followed by the writes (tests/c/test_depth.c). */
int64_t spanfx_depth_write(const spanfx_depth_unit *u, const int64_t *z, int reg_frac, int64_t m, int64_t j,
                           int64_t i0, const uint16_t *codes, int32_t prim, uint16_t *rgb, int32_t *ids,
                           uint64_t *sat);

/* A run of fragments of one row: m fragments of row j from column i0. */
typedef struct spanfx_depth_seg {
    int64_t j, i0, m;
    int32_t prim; /* the primitive its passing fragments write as their id */
} spanfx_depth_seg;

/* spanfx_depth_write over the nseg runs of a block of fragments (their z and colour codes
 * consecutive in z and codes, run after run; each run of its own primitive, so that a block may
 * gather several primitives' runs in stream order), rgb and ids rows of width W from the
 * buffer's first, row0 (they hold the same band of rows as the buffer): the same buffer, frame
 * and count as spanfx_depth_write run by run (tests/c/test_depth.c). Returns the number that
 * passed. */
int64_t spanfx_depth_write_segs(const spanfx_depth_unit *u, const int64_t *z, int reg_frac, const spanfx_depth_seg *seg,
                                int nseg, const uint16_t *codes, uint16_t *rgb, int32_t *ids, int64_t W, uint64_t *sat);

#endif
