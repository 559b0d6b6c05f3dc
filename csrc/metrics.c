/* The shading-error figures of a frame in one pass (pyharness/metrics.py, docs/metrics.md).
 *
 * A sweep measures hundreds of frames a minute, and most of a frame is background: the
 * figures are gathered here pixel by pixel rather than over whole-frame arrays. The errors
 * against the correctly rounded reference code are integers, so their sums are exact; the
 * sum of squares against the unrounded value is a double summed in raster order (the same
 * figure on every run and build). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "spanfx.h"

static double ref_code(double v, double scale)
{
    /* clamp to [0, 1], scale, round half to even (the default rounding mode of rint) */
    const double c = v < 0.0 ? 0.0 : v > 1.0 ? 1.0 : v;
    return c * scale;
}

int spanfx_frame_errors(int64_t n_pix, const uint16_t *model, const int32_t *model_id, const double *ref,
                        const int32_t *ref_id, int out_bits, int depth_unit, double over_lsb, int64_t *hist,
                        int64_t *over, spanfx_frame_error_figures *st, char *err, size_t errlen)
{
    if (out_bits < 1 || out_bits > 16 || n_pix < 0) {
        snprintf(err, errlen, "frame errors: out_bits %d outside 1..16 or %lld pixels", out_bits, (long long)n_pix);
        return -1;
    }
    memset(st, 0, sizeof *st);
    memset(hist, 0, sizeof(int64_t) * SPANFX_ERROR_HIST);
    const double scale = (double)((1 << out_bits) - 1);
    /* the figures in locals: st and hist may alias for all the compiler knows, and would be
     * stored and reloaded every pixel. The same operations in the same order as into st. */
    int64_t max_abs = 0, coverage_mismatch = 0, covered = 0, prim_mismatch = 0, vis_max = 0, n_over = 0;
    int64_t sum_err = 0, sum_err2 = 0, measured = 0;
    double sum_exact2 = 0.0, max_exact = 0.0;
    for (int64_t i = 0; i < n_pix; i++) {
        const int cm = model_id[i] >= 0, cr = ref_id[i] >= 0;
        coverage_mismatch += cm ^ cr;
        if (!(cm & cr)) continue;
        covered++;
        const int same = model_id[i] == ref_id[i];
        int64_t worst = 0;
        double e_abs[3];
        int64_t e_code[3];
        for (int c = 0; c < 3; c++) {
            const double v = ref[3 * i + c];
            if (!isfinite(v)) {
                snprintf(err, errlen, "frame errors: the reference is %g at pixel %lld channel %d", v, (long long)i, c);
                return -1;
            }
            const double exact = ref_code(v, scale);
            e_code[c] = (int64_t)model[3 * i + c] - (int64_t)rint(exact);
            e_abs[c] = (double)model[3 * i + c] - exact;
            const int64_t a = e_code[c] < 0 ? -e_code[c] : e_code[c];
            if (a > worst) worst = a;
        }
        if (!same) {
            prim_mismatch++;
            if (worst > vis_max) vis_max = worst;
        } else if ((double)worst > over_lsb) {
            over[n_over++] = i;
        }
        if (!same && depth_unit) continue;
        for (int c = 0; c < 3; c++) {
            const int64_t a = e_code[c] < 0 ? -e_code[c] : e_code[c];
            hist[a]++;
            if (a > max_abs) max_abs = a;
            sum_err += e_code[c];
            sum_err2 += e_code[c] * e_code[c];
            sum_exact2 += e_abs[c] * e_abs[c];
            const double ae = fabs(e_abs[c]);
            if (ae > max_exact) max_exact = ae;
        }
        measured += 3;
    }
    st->coverage_mismatch = coverage_mismatch;
    st->pixels_covered = covered;
    st->primitive_mismatch = prim_mismatch;
    st->visibility_max = vis_max;
    st->n_over = n_over;
    st->sum_err = sum_err;
    st->sum_err2 = sum_err2;
    st->sum_exact2 = sum_exact2;
    st->max_exact = max_exact;
    st->channels_measured = measured;
    st->hist_len = st->channels_measured ? max_abs + 1 : 0;
    return 0;
}
