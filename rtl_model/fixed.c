/* fixed.c: rounding, narrowing and wide products; the contract is in fixed.h. */
#include "fixed.h"

fx_u128 fx_mul_u64_words(uint64_t a, uint64_t b)
{
    uint64_t a0 = a & 0xffffffffu, a1 = a >> 32;
    uint64_t b0 = b & 0xffffffffu, b1 = b >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffu) + (p10 & 0xffffffffu);
    fx_u128 r;
    r.lo = (p00 & 0xffffffffu) | (mid << 32);
    r.hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
    return r;
}

/* Bit i (0..127) of m. */
static uint64_t bit128(fx_u128 m, int i)
{
    return i >= 64 ? (m.hi >> (i - 64)) & 1u : (m.lo >> i) & 1u;
}

uint64_t fx_shr_mag_words(fx_u128 m, int n, fx_round rnd, int *too_big)
{
    const uint64_t limit = (UINT64_C(1) << 62) - 1u;
    fx_u128 q;
    int sticky = 0, half = 0;
    if (n == 0) {
        q = m;
    } else if (n < 64) {
        q.lo = (m.lo >> n) | (m.hi << (64 - n));
        q.hi = m.hi >> n;
    } else {
        q.lo = n == 64 ? m.hi : (n < 128 ? m.hi >> (n - 64) : 0);
        q.hi = 0;
    }
    if (n > 0) {
        half = (int)bit128(m, n - 1);
        /* sticky: any bit below n-1 */
        if (n - 1 >= 64) {
            uint64_t mask_hi = (n - 1 - 64) == 0 ? 0 : ((UINT64_C(1) << (n - 1 - 64)) - 1u);
            sticky = (m.lo != 0) || ((m.hi & mask_hi) != 0);
        } else if (n - 1 > 0) {
            sticky = (m.lo & ((UINT64_C(1) << (n - 1)) - 1u)) != 0;
        }
    }
    if (rnd != FX_TRUNC && half && (rnd == FX_HALF_UP || sticky || (q.lo & 1u))) {
        q.lo += 1u;
        if (q.lo == 0) q.hi += 1u;
    }
    *too_big = 0;
    if (q.hi != 0 || q.lo > limit) {
        *too_big = 1;
        return limit;
    }
    return q.lo;
}
