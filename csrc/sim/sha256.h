/* sha256.h: SHA-256 (FIPS 180-4), for checking vector files against their manifest. */
#ifndef SPANFX_SIM_SHA256_H
#define SPANFX_SIM_SHA256_H

#include <stddef.h>
#include <stdint.h>

typedef struct sha256_ctx {
    uint32_t h[8];
    uint64_t bytes;
    unsigned char block[64];
    size_t used;
} sha256_ctx;

void sha256_init(sha256_ctx *c);
void sha256_update(sha256_ctx *c, const void *data, size_t n);
/* Writes the digest as 64 lowercase hex characters and a NUL. */
void sha256_hex(sha256_ctx *c, char out[65]);

#endif
