/* check.h: the minimal assertion harness of the C tests. Each test program prints one line per
 * failed check and a closing "N passed, N failed" line; its exit status is the failure count
 * (capped), so make stops on the first failing program. */
#ifndef SPANFX_CHECK_H
#define SPANFX_CHECK_H

#include <stdio.h>

static int check_passed, check_failed;

#define CHECK(cond, ...)                                                     \
    do {                                                                     \
        if (cond) {                                                          \
            check_passed++;                                                  \
        } else {                                                             \
            check_failed++;                                                  \
            if (check_failed <= 20) {                                        \
                printf("%s:%d: check failed: %s: ", __FILE__, __LINE__, #cond); \
                printf(__VA_ARGS__);                                         \
                printf("\n");                                                \
            }                                                                \
        }                                                                    \
    } while (0)

static int check_report(const char *name)
{
    printf("%s: %d passed, %d failed\n", name, check_passed, check_failed);
    return check_failed > 100 ? 100 : check_failed;
}

/* Deterministic generator for test stimulus (splitmix64). */
static unsigned long long check_rng_state = 0x5eed5eedULL;
static inline unsigned long long check_rand(void)
{
    unsigned long long z = (check_rng_state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

#endif
