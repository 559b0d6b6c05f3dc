/* vectors_units.c: unit-level vector stimulus and responses (contract in vectors_units.h). */
#include "vectors_units.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "vectors.h"

static uint64_t splitmix(uint64_t *state)
{
    uint64_t z = (*state += UINT64_C(0x9e3779b97f4a7c15));
    z = (z ^ (z >> 30)) * UINT64_C(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94d049bb133111eb);
    return z ^ (z >> 31);
}

void spanfx_unit_ctx_init(spanfx_unit_ctx *u, const spanfx_design *d)
{
    u->d = *d;
    spanfx_persp_init(&u->persp, d, fx_sq(d->dda_int_bits, d->dda_frac_bits));
    spanfx_recip_init(&u->recip, d);
    spanfx_norm_init(&u->norm, d);
    spanfx_power_init(&u->power, d);
}

void spanfx_unit_eval(spanfx_unit_ctx *u, int which, int64_t *r)
{
    switch (which) {
    case SPANFX_VF_RECIP: {
        spanfx_recip q = spanfx_recip_eval(&u->recip, (uint64_t)r[0], NULL);
        r[1] = (int64_t)q.mant;
        r[2] = q.shift;
        break;
    }
    case SPANFX_VF_NORM_RSQRT: {
        uint64_t mant;
        int e;
        spanfx_norm_rsqrt(&u->norm, (uint64_t)r[0], &mant, &e);
        r[1] = (int64_t)mant;
        r[2] = e;
        break;
    }
    case SPANFX_VF_NORM_VEC: {
        spanfx_counters c;
        memset(&c, 0, sizeof c);
        int64_t in[3] = {r[0], r[1], r[2]};
        int32_t out[3];
        const int64_t *const ip[3] = {&in[0], &in[1], &in[2]};
        int32_t *const op[3] = {&out[0], &out[1], &out[2]};
        spanfx_norm_run(&u->norm, ip, 1, op, &c);
        r[3] = out[0];
        r[4] = out[1];
        r[5] = out[2];
        r[6] = (out[0] | out[1] | out[2]) == 0;
        break;
    }
    case SPANFX_VF_POWER:
        if (u->power.n != (int)r[0]) spanfx_power_load(&u->power, (int)r[0]);
        r[2] = spanfx_power_eval(&u->power, r[1]);
        break;
    case SPANFX_VF_PERSP: {
        uint64_t sat = 0;
        r[2] = spanfx_persp_divide(&u->persp, r[0], r[1], &sat);
        break;
    }
    default: break;
    }
}

typedef struct rec_buf {
    int64_t *v;
    size_t n, cap;
    int nf;
    int failed;
} rec_buf;

static int64_t *push(rec_buf *b)
{
    if (b->failed) return NULL;
    if (b->n == b->cap) {
        size_t cap = b->cap ? 2 * b->cap : 4096;
        int64_t *v = realloc(b->v, cap * (size_t)b->nf * sizeof *v);
        if (!v) {
            b->failed = 1;
            return NULL;
        }
        b->v = v;
        b->cap = cap;
    }
    int64_t *r = b->v + b->n * (size_t)b->nf;
    memset(r, 0, (size_t)b->nf * sizeof *r);
    b->n++;
    return r;
}

/* Input records of each unit file; the outputs are filled afterwards. */
static void stimulus(const spanfx_design *d, int which, uint64_t seed, int level, const int32_t *shin, int nshin,
                     rec_buf *b)
{
    /* each file's own sequence: its number as the unit files were first numbered (after 21 trace
     * kinds), so that files added later leave the others' stimulus as it was */
    uint64_t st = seed ^ ((uint64_t)(which - SPANFX_VF_RECIP + 21) << 56);
    const int64_t exhaustive = level >= 2 ? 65537 : 4097;
    const int draws = level >= 2 ? 65536 : 1024, draws_small = level >= 2 ? 4096 : 512;
    int64_t *r;
    switch (which) {
    case SPANFX_VF_RECIP:
        /* every small area, then edges and draws at each larger bit length */
        for (int64_t a = 1; a < (level >= 2 ? 65536 : 1024); a++)
            if ((r = push(b))) r[0] = a;
        for (int bits = level >= 2 ? 17 : 11; bits <= 62; bits++) {
            uint64_t lo = UINT64_C(1) << (bits - 1);
            if ((r = push(b))) r[0] = (int64_t)lo;
            if ((r = push(b))) r[0] = (int64_t)(2 * lo - 1);
            for (int k = 0; k < (level >= 2 ? 64 : 4); k++)
                if ((r = push(b))) r[0] = (int64_t)(lo | (splitmix(&st) & (lo - 1)));
        }
        break;
    case SPANFX_VF_NORM_RSQRT: {
        if (d->norm_method == SPANFX_NORM_EXACT) break;
        const int64_t codes = INT64_C(4) << d->norm_sq_frac_bits;
        if (codes <= exhaustive) {
            for (int64_t S = 1; S < codes; S++)
                if ((r = push(b))) r[0] = S;
        } else {
            const int64_t edges[3] = {1, INT64_C(1) << d->norm_sq_frac_bits, codes - 1};
            for (int k = 0; k < 3; k++)
                if ((r = push(b))) r[0] = edges[k];
            for (int k = 0; k < draws; k++)
                if ((r = push(b))) r[0] = 1 + (int64_t)(splitmix(&st) % (uint64_t)(codes - 1));
        }
        break;
    }
    case SPANFX_VF_NORM_VEC: {
        const int fn = d->normal_dda_frac_bits;
        const int64_t one = INT64_C(1) << fn;
        const int64_t fixed[6][3] = {{0, 0, 0}, {one, 0, 0}, {0, -one, 0}, {0, 0, one}, {1, 0, 0}, {one, one, one}};
        for (int k = 0; k < 6; k++)
            if ((r = push(b))) memcpy(r, fixed[k], sizeof fixed[k]);
        for (int k = 0; k < draws_small; k++) {
            /* components in (-1.25, 1.25), shortened by a random shift to reach tiny lengths */
            int shift = (int)(splitmix(&st) % (uint64_t)(fn + 1)) * (k % 4 == 0);
            if (!(r = push(b))) break;
            for (int i = 0; i < 3; i++) {
                int64_t span = one + one / 4;
                int64_t v = (int64_t)(splitmix(&st) % (uint64_t)(2 * span + 1)) - span;
                r[i] = fx_floor_shr(v, shift);
            }
        }
        break;
    }
    case SPANFX_VF_PERSP: {
        if (d->interp != SPANFX_INTERP_PERSPECTIVE) break;
        /* q from one LSB to 1 (a primitive's nearest vertex), every tenth at a power of two; a q
         * for an attribute within the register's range, its ends included */
        const int f = d->dda_frac_bits;
        const fx_fmt reg = fx_sq(d->dda_int_bits, f);
        const int64_t one = INT64_C(1) << f;
        const int64_t edges[5][2] = {{0, one}, {fx_max(reg), one}, {fx_min(reg), one}, {one, 1}, {-1, one}};
        for (int k = 0; k < 5; k++)
            if ((r = push(b))) { r[0] = edges[k][0]; r[1] = edges[k][1]; }
        /* ties: a q over q = 2^(f+1) is half of a q, halfway between two codes for an odd a q */
        for (int64_t a = -7; a <= 7 && d->dda_int_bits >= 2; a += 2)
            if ((r = push(b))) { r[0] = a; r[1] = 2 * one; }
        for (int k = 0; k < draws; k++) {
            if (!(r = push(b))) break;
            const int shift = (int)(splitmix(&st) % (uint64_t)(f + 1));
            const int64_t q = k % 10 == 0 ? one >> shift : 1 + (int64_t)(splitmix(&st) % (uint64_t)one);
            const uint64_t range = (uint64_t)fx_max(reg) + 1u;
            const int64_t a = (int64_t)(splitmix(&st) % (2u * range)) - (int64_t)range;
            r[1] = q;
            r[0] = (int64_t)llround(ldexp((double)a, -f) * (double)q); /* IEEE products: the same everywhere */
        }
        break;
    }
    case SPANFX_VF_POWER: {
        const int f = d->power_frac_bits;
        const int64_t one = INT64_C(1) << f;
        for (int j = 0; j < nshin; j++) {
            int dup = 0;
            for (int i = 0; i < j; i++) dup |= shin[i] == shin[j];
            if (dup) continue;
            if (one + 1 <= exhaustive) {
                for (int64_t x = 0; x <= one; x++)
                    if ((r = push(b))) { r[0] = shin[j]; r[1] = x; }
            } else {
                for (int k = 0; k < draws_small; k++)
                    if ((r = push(b))) { r[0] = shin[j]; r[1] = k < 2 ? k * one : (int64_t)(splitmix(&st) % (uint64_t)(one + 1)); }
            }
        }
        break;
    }
    default: break;
    }
}

int spanfx_unit_vectors(const spanfx_design *d, int which, uint64_t seed, int level, const int32_t *shininess,
                        int n_shininess, int64_t **v, size_t *n, char *err, size_t errlen)
{
    spanfx_vlayout l;
    spanfx_vector_layout(d, which, &l);
    rec_buf b = {NULL, 0, 0, l.nfields, 0};
    stimulus(d, which, seed, level, shininess, n_shininess, &b);
    spanfx_unit_ctx *u = malloc(sizeof *u);
    if (b.failed || !u) {
        free(b.v);
        free(u);
        snprintf(err, errlen, "vectors: out of memory for %s", l.file);
        return -1;
    }
    spanfx_unit_ctx_init(u, d);
    for (size_t k = 0; k < b.n; k++) spanfx_unit_eval(u, which, b.v + k * (size_t)l.nfields);
    free(u);
    *v = b.v;
    *n = b.n;
    return 0;
}
