/* Depth unit, from its contract (depth.h): every compare function on a written-out table of
 * fragments (first against the cleared buffer, then equal, nearer and farther codes), the buffer
 * keeping exactly the passing codes, z rounded to nearest even into uQ0.depth_bits with ties
 * and saturation (counted) at both ends. */
#define _POSIX_C_SOURCE 200112L
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "../../rtl_model/depth.h"
#include "../../rtl_model/design.h"

enum { LESS = 0, LEQUAL, GREATER, GEQUAL, ALWAYS };

/* One fragment at pixel 0 with code c (given at the buffer's own bits, so no rounding). */
static int frag(const spanfx_depth_unit *u, int64_t c, int64_t *old)
{
    int64_t z = c, zc;
    uint8_t pass;
    uint64_t sat = 0;
    spanfx_depth_run(u, &z, u->bits, 1, 0, 0, &zc, old, &pass, &sat);
    CHECK(zc == c && sat == 0, "code %lld kept as %lld", (long long)c, (long long)zc);
    return pass;
}

static void compare_table(void)
{
    static const char *names[] = {"less", "lequal", "greater", "gequal", "always"};
    /* after a first fragment of 100: does 100, 99, 101 pass? (then the buffer is reset) */
    static const int want[5][3] = {
        {0, 1, 0}, /* less:    equal no, nearer (smaller) yes, farther no */
        {1, 1, 0}, /* lequal:  equal yes */
        {0, 0, 1}, /* greater: only larger */
        {1, 0, 1}, /* gequal:  equal or larger */
        {1, 1, 1}, /* always */
    };
    static const int64_t second[3] = {100, 99, 101};
    for (int f = LESS; f <= ALWAYS; f++) {
        spanfx_design d;
        spanfx_design_set_default(&d);
        d.width = 4;
        d.height = 2;
        d.depth_bits = 16;
        d.depth_func = f;
        for (int k = 0; k < 3; k++) {
            spanfx_depth_unit u;
            CHECK(spanfx_depth_init(&u, &d) == 0, "init");
            int64_t old;
            /* the cleared buffer lets the first fragment through, whatever its code */
            CHECK(frag(&u, 100, &old) == 1, "%s: first fragment passes the cleared buffer", names[f]);
            CHECK(old == (f == GREATER || f == GEQUAL ? -1 : 65536), "%s: cleared to %lld", names[f], (long long)old);
            const int p = frag(&u, second[k], &old);
            CHECK(p == want[f][k], "%s: %lld after 100 %s", names[f], (long long)second[k], p ? "passed" : "failed");
            CHECK(old == 100, "%s: the buffer held the first code (%lld)", names[f], (long long)old);
            int64_t now;
            frag(&u, 50, &now);
            CHECK(now == (p ? second[k] : 100), "%s: the buffer keeps the passing code (%lld)", names[f],
                  (long long)now);
            spanfx_depth_free(&u);
        }
    }
}

static void rounding_and_saturation(void)
{
    spanfx_design d;
    spanfx_design_set_default(&d);
    d.width = 8;
    d.height = 1;
    d.depth_bits = 8;
    d.depth_func = ALWAYS;
    spanfx_depth_unit u;
    CHECK(spanfx_depth_init(&u, &d) == 0, "init");
    /* z at 12 fraction bits into 8: ties to even, 1.0 and above saturate to 255, below 0 to 0 */
    const int64_t z[8] = {0x108, 0x118, 0x117, 0x119, 0xFF8, 0x1000, -9, 0x0FF7};
    const int64_t want[8] = {0x10, 0x12, 0x11, 0x12, 0xFF, 0xFF, 0, 0xFF};
    int64_t zc[8], old[8];
    uint8_t pass[8];
    uint64_t sat = 0;
    const int64_t n = spanfx_depth_run(&u, z, 12, 8, 0, 0, zc, old, pass, &sat);
    CHECK(n == 8, "always passes every fragment (%lld)", (long long)n);
    for (int k = 0; k < 8; k++)
        CHECK(zc[k] == want[k], "z %#llx -> %#llx, want %#llx", (unsigned long long)z[k], (unsigned long long)zc[k],
              (unsigned long long)want[k]);
    /* 0xFF8 rounds to 256 (saturates), 0x1000 is 256, -9 rounds to -1 (saturates to 0); 0xFF7 rounds to 255 */
    CHECK(sat == 3, "three saturations counted (%llu)", (unsigned long long)sat);
    for (int k = 0; k < 8; k++) CHECK(u.zbuf[k] == want[k], "buffer word %d", k);
    spanfx_depth_free(&u);
}

/* The fused test-and-write of untraced frames against the test followed by the writes, on
 * runs of fragments with z across the whole register (saturating at both ends), for every
 * compare function, over a buffer that already holds earlier fragments. */
static void fused_write_is_run_then_writes(void)
{
    uint64_t state = 12345;
    for (int f = LESS; f <= ALWAYS; f++)
        for (int bits = 4; bits <= 24; bits += 10) {
            spanfx_design d;
            spanfx_design_set_default(&d);
            d.width = 64;
            d.height = 2;
            d.depth_bits = bits;
            d.depth_func = f;
            spanfx_depth_unit a, b;
            CHECK(spanfx_depth_init(&a, &d) == 0 && spanfx_depth_init(&b, &d) == 0, "init");
            uint16_t rgb_a[64 * 3] = {0}, rgb_b[64 * 3] = {0};
            int32_t ids_a[64], ids_b[64];
            for (int k = 0; k < 64; k++) ids_a[k] = ids_b[k] = -1;
            for (int round = 0; round < 40; round++) {
                const int reg_frac = 26, m = 1 + (int)(state % 40), i0 = (int)((state >> 8) % (uint64_t)(64 - m + 1));
                int64_t z[64], zc[64], old[64];
                uint16_t codes[64 * 3];
                uint8_t pass[64];
                for (int k = 0; k < m; k++) {
                    state = state * 6364136223846793005u + 1442695040888963407u;
                    /* mostly inside [0, 1), some beyond either end; ties to even at the buffer's bits */
                    z[k] = (int64_t)(state >> 36) - (INT64_C(1) << 26) / 16;
                    for (int ch = 0; ch < 3; ch++) codes[3 * k + ch] = (uint16_t)(state >> (8 * ch));
                }
                uint64_t sa = 0, sb = 0;
                const int64_t na = spanfx_depth_run(&a, z, reg_frac, m, 1, i0, zc, old, pass, &sa);
                for (int k = 0; k < m; k++)
                    if (pass[k]) {
                        ids_a[i0 + k] = round;
                        for (int ch = 0; ch < 3; ch++) rgb_a[3 * (i0 + k) + ch] = codes[3 * k + ch];
                    }
                const int64_t nb = spanfx_depth_write(&b, z, reg_frac, m, 1, i0, codes, round, rgb_b + 3 * i0,
                                                      ids_b + i0, &sb);
                CHECK(na == nb && sa == sb, "func %d bits %d: %lld passed, %llu saturated; fused %lld, %llu", f, bits,
                      (long long)na, (unsigned long long)sa, (long long)nb, (unsigned long long)sb);
            }
            CHECK(memcmp(a.zbuf, b.zbuf, 128 * sizeof *a.zbuf) == 0, "func %d bits %d: buffers differ", f, bits);
            CHECK(memcmp(rgb_a, rgb_b, sizeof rgb_a) == 0 && memcmp(ids_a, ids_b, sizeof ids_a) == 0,
                  "func %d bits %d: frames differ", f, bits);
            spanfx_depth_free(&a);
            spanfx_depth_free(&b);
        }
}

/* A block of runs on several rows in one call against spanfx_depth_write run by run: the same
 * buffer, frame, passes and saturation count, runs overlapping one another within a block, z
 * within range or beyond either end, blocks of 1 to 300 fragments, runs at the row's end, the
 * block's unit holding a band of rows that starts below the frame's first. With
 * `kernel` the block writes take the AVX2 kernel (depth256.h) where the processor has it;
 * without, SPANFX_DEPTH256=0 keeps the fragment loop. */
static void block_write_is_runs(int kernel)
{
    if (kernel)
        unsetenv("SPANFX_DEPTH256");
    else
        setenv("SPANFX_DEPTH256", "0", 1);
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    __builtin_cpu_init();
    const int avx2 = __builtin_cpu_supports("avx2");
#else
    const int avx2 = 0;
#endif
    uint64_t state = 777;
    enum { WD = 48, HT = 4, B0 = 5 };
    for (int f = LESS; f <= ALWAYS; f++)
        for (int bits = 6; bits <= 24; bits += 9) {
            spanfx_design d;
            spanfx_design_set_default(&d);
            d.width = WD;
            d.height = HT;
            d.depth_bits = bits;
            d.depth_func = f;
            spanfx_depth_unit a, b;
            CHECK(spanfx_depth_init(&a, &d) == 0 && spanfx_depth_init(&b, &d) == 0, "init");
            CHECK(b.kernel == (kernel && avx2), "the depth kernel %s", kernel && avx2 ? "on" : "off");
            b.row0 = B0;
            static uint16_t rgb_a[WD * HT * 3], rgb_b[WD * HT * 3];
            int32_t ids_a[WD * HT], ids_b[WD * HT];
            memset(rgb_a, 0, sizeof rgb_a);
            memset(rgb_b, 0, sizeof rgb_b);
            for (int k = 0; k < WD * HT; k++) ids_a[k] = ids_b[k] = -1;
            for (int round = 0; round < 30; round++) {
                spanfx_depth_seg seg[64];
                int64_t z[320];
                uint16_t codes[320 * 3];
                int nseg = 0, n = 0;
                const int want = 1 + (int)(state % 300), clean = round % 2;
                while (n < want && nseg < 64) {
                    state = state * 6364136223846793005u + 1442695040888963407u;
                    const int m = 1 + (int)((state >> 20) % 20), i0 = (int)((state >> 30) % (uint64_t)(WD - m + 1));
                    seg[nseg].j = (int64_t)((state >> 40) % HT);
                    seg[nseg].i0 = i0;
                    seg[nseg].m = m;
                    seg[nseg].prim = 64 * round + nseg; /* runs of several primitives in one block */
                    for (int k = 0; k < m; k++) {
                        state = state * 6364136223846793005u + 1442695040888963407u;
                        /* odd rounds: some z beyond either end (saturating); even: within */
                        z[n + k] = clean ? (int64_t)(state >> 40) + 4096 : (int64_t)(state >> 37) - (INT64_C(1) << 26) / 8;
                        for (int ch = 0; ch < 3; ch++) codes[3 * (n + k) + ch] = (uint16_t)(state >> (8 * ch));
                    }
                    n += m;
                    nseg++;
                }
                uint64_t sa = 0, sb = 0;
                int64_t na = 0, off = 0;
                for (int s = 0; s < nseg; s++) {
                    const int64_t at = seg[s].j * WD + seg[s].i0;
                    na += spanfx_depth_write(&a, z + off, 26, seg[s].m, seg[s].j, seg[s].i0, codes + off * 3,
                                             seg[s].prim, rgb_a + at * 3, ids_a + at, &sa);
                    off += seg[s].m;
                }
                /* b holds a band of rows from frame row B0: its buffer's, rgb_b's and ids_b's first */
                spanfx_depth_seg segb[64];
                for (int s = 0; s < nseg; s++) {
                    segb[s] = seg[s];
                    segb[s].j += B0;
                }
                const int64_t nb = spanfx_depth_write_segs(&b, z, 26, segb, nseg, codes, rgb_b, ids_b, WD, &sb);
                CHECK(na == nb && sa == sb, "func %d bits %d round %d: %lld passed, %llu saturated; block %lld, %llu", f,
                      bits, round, (long long)na, (unsigned long long)sa, (long long)nb, (unsigned long long)sb);
            }
            CHECK(memcmp(a.zbuf, b.zbuf, WD * HT * sizeof *a.zbuf) == 0, "func %d bits %d: buffers differ", f, bits);
            CHECK(memcmp(rgb_a, rgb_b, sizeof rgb_a) == 0 && memcmp(ids_a, ids_b, sizeof ids_a) == 0,
                  "func %d bits %d: frames differ", f, bits);
            spanfx_depth_free(&a);
            spanfx_depth_free(&b);
        }
}

int main(void)
{
    compare_table();
    rounding_and_saturation();
    fused_write_is_run_then_writes();
    block_write_is_runs(1);
    block_write_is_runs(0);
    return check_report("test_depth");
}
