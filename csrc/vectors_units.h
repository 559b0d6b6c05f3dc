/* vectors_units.h: stimulus and expected responses of the unit-level vector files (reciprocal,
 * normaliser, specular power), shared by the writer and spanfx-sim.
 *
 * Stimulus is exhaustive where a unit's input space is small and otherwise drawn from a
 * splitmix64 sequence started at the manifest's seed (integer arithmetic only, so the same
 * everywhere), with the edge cases of each format added. Levels, as TestFloat's: level 1
 * (golden sets kept in the repository) is exhaustive up to 2^12 + 1 codes (every 12-bit power
 * input) and draws 1024 random inputs otherwise (512 vectors or power inputs per exponent; for
 * the reciprocal every area below 2^10, then both ends and 4 draws of each bit length up to
 * 62); level 2 is exhaustive up to 2^16 + 1 codes and draws 65536 (4096; every area below 2^16,
 * 64 draws per bit length).
 */
#ifndef SPANFX_VECTORS_UNITS_H
#define SPANFX_VECTORS_UNITS_H

#include <stddef.h>
#include <stdint.h>

#include "../rtl_model/normalise.h"
#include "../rtl_model/persp.h"
#include "../rtl_model/power.h"
#include "../rtl_model/recip.h"
#include "spanfx.h"

typedef struct spanfx_unit_ctx {
    spanfx_design d;
    spanfx_recip_unit recip;
    spanfx_norm_unit norm;
    spanfx_power_unit power;  /* loaded with the last exponent asked for */
    spanfx_persp_unit persp;  /* in the colour accumulators */
} spanfx_unit_ctx;

void spanfx_unit_ctx_init(spanfx_unit_ctx *u, const spanfx_design *d);

/* Fills the output fields of record r of unit file `which` from its input fields. */
void spanfx_unit_eval(spanfx_unit_ctx *u, int which, int64_t *r);

/* The records of unit file `which`: *v (malloc'd, n x fields, caller frees), *n. */
int spanfx_unit_vectors(const spanfx_design *d, int which, uint64_t seed, int level, const int32_t *shininess,
                        int n_shininess, int64_t **v, size_t *n, char *err, size_t errlen);

#endif
