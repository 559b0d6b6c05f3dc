/* fixed.c: rounding, narrowing and wide products; the contract is in fixed.h. */
#include "fixed.h"

int64_t fx_shr(int64_t v, int n, fx_round mode)
{
    if (n <= 0) return v;
    int64_t q = fx_floor_shr(v, n);
    if (mode == FX_TRUNC) return q;
    /* rem = v - q*2^n in [0, 2^n), computed without signed overflow. */
    uint64_t rem = (uint64_t)v - ((uint64_t)q << n);
    uint64_t half = UINT64_C(1) << (n - 1);
    if (rem > half || (rem == half && (mode == FX_HALF_UP || (q & 1))))
        q += 1;
    return q;
}

int64_t fx_narrow(int64_t v, int shift, fx_fmt out, fx_round rnd, fx_ovf ovf, uint64_t *events)
{
    int64_t lo = fx_min(out), hi = fx_max(out);
    int64_t r;
    if (shift >= 0) {
        r = fx_shr(v, shift, rnd);
    } else {
        int k = -shift;
        /* A left shift is exact; it overflows the format iff v is outside [lo, hi] / 2^k. */
        if (v > fx_floor_shr(hi, k) || v < -fx_floor_shr(-lo, k)) {
            if (events) (*events)++;
            if (ovf == FX_SAT) return v > 0 ? hi : lo;
            return fx_wrap_bits((uint64_t)v << k, fx_width(out), out.is_signed);
        }
        return fx_u2s((uint64_t)v << k);
    }
    if (r > hi || r < lo) {
        if (events) (*events)++;
        if (ovf == FX_SAT) return r > hi ? hi : lo;
        return fx_wrap(r, out);
    }
    return r;
}

fx_u128 fx_mul_u64(uint64_t a, uint64_t b)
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

uint64_t fx_shr_mag(fx_u128 m, int n, fx_round rnd, int *too_big)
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
