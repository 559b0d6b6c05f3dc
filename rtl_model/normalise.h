/* normalise.h: the normaliser of the Phong path: N' = N / |N| without a square root or a
 * divide per pixel (except for the `exact` reference method).
 *
 * Datapath
 *   in   N_i, the span DDA's normal registers, saturated (sat[normalise]) to sQ1.f_n
 *        (f_n = normal_dda_frac_bits; an interpolated unit normal has |N_i| <= 1).
 *   s    S = sum N_i^2 truncated to uQ2.f_s (f_s = norm_sq_frac_bits, even), saturating at 4.
 *   r    r ~ 1/sqrt(s) as a mantissa R in uQ1.f_r (f_r = norm_frac_bits) and a power of two:
 *        r = R 2^-f_r 2^e.
 *   out  N'_i = N_i r, rounded with norm_round to sQ1.f_u (f_u = unit_frac_bits), saturating.
 *
 * Methods for r, and their error. For the table methods "LSB" is one unit of the mantissa R
 * (2^-f_r, relative to 2^e), measured against the exact 1/sqrt(s) of the truncated input s over
 * its whole domain (0, 4); the series methods are measured in value over s in [1/2, 1] (two unit
 * normals up to 90 degrees apart). tests/c/test_normalise.c walks every code of s at f_s = 8, 12,
 * 16 with f_r = 8, 12, 16, 20 and k = 4, 6, 8 and enforces each bound below, its direction, and
 * monotonicity (r non-increasing in s for s <= 3/2, the reach of interpolated unit normals);
 * `test_normalise -v` prints the measured figures. tests/c/test_blocks.c checks the block
 * loops of spanfx_norm_run against this contract read a pixel at a time (every method and
 * rounding mode, random formats, saturating, short and degenerate inputs).
 *   exact     N'_i = round(N_i / sqrt(N.N)) in double (IEEE sqrt and divide, so the same on
 *             every compiler): within 0.5 LSB of sQ1.f_u, the unit's own reference. r is not
 *             formed.
 *   none      r = 1. Error 1/sqrt(s) - 1: 0.414 in value at s = 1/2, unbounded toward s = 0;
 *             always downward (a shorter normal, a darker pixel).
 *   taylor1   r = (3 - s) / 2, first order about s = 1: <= 0.1643 in value on [1/2, 1]
 *             (+ 2 LSB), downward (the series alternates; the first dropped term is positive).
 *   taylor2   r = 1 - (s-1)/2 + 3 (s-1)^2 / 8: <= 0.0705 in value on [1/2, 1] (+ 4 LSB), downward.
 *             Its two truncated terms step at different codes, so r may rise by 1 LSB between
 *             neighbouring inputs (monotonic within 1 LSB).
 *   lut       s normalised by an even shift to m in [1/4, 1), s = m 4^q; a ROM of 3 2^(k-2)
 *             entries (k = norm_lut_bits; 3/4 of a 2^k table, since m < 1/4 never occurs)
 *             indexed by the leading k bits of m holds round(1/sqrt(midpoint)) in uQ1.f_r; r =
 *             ROM 2^-q. Error <= 2^(f_r - k + 1) + 0.5 LSB (half an interval times the slope
 *             at m = 1/4), either direction. ROM bits 3 2^(k-2) (f_r + 1).
 *   lut_lerp  3 2^(k-2) + 1 entries at interval ends, linear interpolation (one multiply,
 *             truncated). 1/sqrt is convex, so the chord lies above it: error <= 3 2^(f_r - 2k)
 *             + 1.5 LSB, upward except for up to 1.5 LSB of entry rounding and truncation.
 *   lut_nr    lut seed, then norm_nr_iterations Newton-Raphson steps y <- y (3 - m y^2) / 2 with
 *             truncated products: relative error e_0 = 2^-k, e_{i+1} = 1.5 e_i^2 + 2^-f_r;
 *             bound 2 e_n 2^f_r + 1 LSB. Measured after converging: <= 2 LSB (k 6, two steps:
 *             1.15 to 1.93 LSB). Not monotonic: the midpoint seeds err by unequal amounts e_L,
 *             e_R on the two sides of an interval boundary, and a step leaves -1.5 e^2, so r
 *             rises there by up to 3 e^2 relative (e before the last step): 2370 LSB at k 4, one
 *             step, f_r 20; 1 LSB once converged. Error-balanced seeds would remove it.
 *
 * Degenerate input. When S = 0 (|N|^2 below one LSB of uQ2.f_s, e.g. at the midpoint between
 * opposite vertex normals) the unit outputs the zero vector, so the pixel receives the ambient
 * term only, and counts the pixel in norm_degenerate. It never divides by zero.
 *
 * Cycles: a pipelined unit accepts a pixel per clock (and costs its multipliers in area); an
 * iterative one shares one multiplier, so a pixel costs its multiplies: 3 for s, 3 for the
 * scaling, plus taylor2 1, lut_lerp 1, lut_nr 3 per iteration, exact f_u + 2 (digit-recurrence
 * divide). `none` is no unit at all: 0 cycles.
 */
#ifndef SPANFX_NORMALISE_H
#define SPANFX_NORMALISE_H

#include <stdint.h>

#include "counters.h"
#include "design.h"

#define SPANFX_NORM_MAX_LUT (3 * (1 << (SPANFX_NORM_MAX_LUT_BITS - 2)) + 1)
#define SPANFX_NORM_MAX_LUT_BITS 12

typedef enum spanfx_norm_method {
    SPANFX_NORM_EXACT = 0,
    SPANFX_NORM_NONE,
    SPANFX_NORM_TAYLOR1,
    SPANFX_NORM_TAYLOR2,
    SPANFX_NORM_LUT,
    SPANFX_NORM_LUT_LERP,
    SPANFX_NORM_LUT_NR
} spanfx_norm_method;

typedef struct spanfx_norm_unit {
    int method;
    int fn, fs, fr, fu;   /* formats: input frac, s frac, r frac, output frac */
    int k;                /* lut index bits */
    int iterations;
    fx_round rnd;
    int lut_entries;
    uint32_t lut[SPANFX_NORM_MAX_LUT];  /* uQ1.fr; zero past lut_entries (norm256_block loads it in runs of eight) */
    int kernel;           /* the table methods' clean blocks eight pixels at a time (norm256.h):
                             0 no, else the kernel's scaling (NORM256_DOUBLE or NORM256_WIDE) */
} spanfx_norm_unit;

void spanfx_norm_init(spanfx_norm_unit *u, const spanfx_design *d);

/* r for a squared length S (uQ2.fs code, S > 0): *mant in uQ1.fr and *e with
 * r = mant 2^-fr 2^e. Not used by `exact`. */
void spanfx_norm_rsqrt(const spanfx_norm_unit *u, uint64_t S, uint64_t *mant, int *e);

/* Normalises n normals given as three channel arrays (register values, fn fraction bits)
 * into out (three channel arrays, sQ1.fu: at most 18 bits). Counts saturation and degenerate
 * inputs in c. */
void spanfx_norm_run(const spanfx_norm_unit *u, const int64_t *const in[3], int64_t n, int32_t *const out[3],
                     spanfx_counters *c);

/* Cycles per pixel (initiation interval); 0 for `none`. */
int spanfx_norm_cycles(const spanfx_norm_unit *u, int pipelined);

/* Pipeline depth of the pipelined unit, the RTL's (rtl_model/verilog/spanfx_normalise.v,
 * measured by tests/test_rtl.py): exact 2 (the saturation and N.N, then the divide, square root
 * and rounding), the others 3 (N.N, 1/sqrt, the scaling), lut_nr one stage more per Newton step. */
int spanfx_norm_latency(const spanfx_norm_unit *u);

/* ROM bits of the method's table (0 without one). */
int64_t spanfx_norm_rom_bits(const spanfx_norm_unit *u);

#endif
