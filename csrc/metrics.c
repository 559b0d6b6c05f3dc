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
    int64_t max_abs = 0;
    for (int64_t i = 0; i < n_pix; i++) {
        const int cm = model_id[i] >= 0, cr = ref_id[i] >= 0;
        st->coverage_mismatch += cm ^ cr;
        if (!(cm & cr)) continue;
        st->pixels_covered++;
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
            st->primitive_mismatch++;
            if (worst > st->visibility_max) st->visibility_max = worst;
        } else if ((double)worst > over_lsb) {
            over[st->n_over++] = i;
        }
        if (!same && depth_unit) continue;
        for (int c = 0; c < 3; c++) {
            const int64_t a = e_code[c] < 0 ? -e_code[c] : e_code[c];
            hist[a]++;
            if (a > max_abs) max_abs = a;
            st->sum_err += e_code[c];
            st->sum_err2 += e_code[c] * e_code[c];
            st->sum_exact2 += e_abs[c] * e_abs[c];
            const double ae = fabs(e_abs[c]);
            if (ae > st->max_exact) st->max_exact = ae;
        }
        st->channels_measured += 3;
    }
    st->hist_len = st->channels_measured ? max_abs + 1 : 0;
    return 0;
}
