/* kernels.h: what the units' vector kernels share (span512.h, span256.h, norm256.h, shade256.h,
 * depth256.h): whether the build has them at all, the switch that puts one aside, and the
 * processor check of the AVX2 ones. Each kernel's header states its contract, the formats it is
 * exact for and the test that holds it to its unit's block or fragment loop. */
#ifndef SPANFX_KERNELS_H
#define SPANFX_KERNELS_H

#include <stdlib.h>

/* x86-64 under gcc or clang; -DSPANFX_PORTABLE builds without them (tests/test_bitexact.py
 * compares that build's frames with these) */
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(SPANFX_PORTABLE)
#define SPANFX_KERNELS 1
#include <immintrin.h>

/* `var`=0 in the environment keeps the loop the kernel stands for: the tests draw with both */
static inline int spanfx_kernel_allowed(const char *var)
{
    const char *env = getenv(var);
    return !(env && env[0] == '0');
}

/* AVX2 and popcnt: the processors the 256-bit kernels run on */
static inline int spanfx_cpu_avx2(void)
{
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt");
}
#else
#define SPANFX_KERNELS 0
#endif

#endif
