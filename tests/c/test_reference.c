/* Reference: a flat-coloured triangle gives exactly its colour; a Gouraud triangle whose vertex
 * colours sample an affine ramp reproduces the ramp at every covered pixel centre to 1e-12. */
#include <math.h>
#include <stdint.h>

#include "check.h"
#include "stream_util.h"

enum { W = 96, H = 64 };
static double rgb[W * H * 3];
static int32_t ids[W * H];
static test_stream ts;

int main(void)
{
    spanfx_design d;
    spanfx_design_set_default(&d);
    d.width = W;
    d.height = H;
    char err[256];
    for (int trial = 0; trial < 100; trial++) {
        int64_t x[3], y[3];
        for (int k = 0; k < 3; k++) {
            x[k] = (int64_t)(check_rand() % ((W + 20) << 4)) - (10 << 4);
            y[k] = (int64_t)(check_rand() % ((H + 20) << 4)) - (10 << 4);
        }
        /* ramp: c(px, py) = a + b px + e py, px and py in pixels */
        double a[3], b[3], e[3], col[9];
        for (int ch = 0; ch < 3; ch++) {
            a[ch] = 0.3 + (double)(check_rand() % 1000) / 2500.0;
            b[ch] = ((double)(check_rand() % 2001) - 1000.0) / 500000.0;
            e[ch] = ((double)(check_rand() % 2001) - 1000.0) / 500000.0;
            for (int k = 0; k < 3; k++) col[k * 3 + ch] = a[ch] + b[ch] * (double)x[k] / 16.0 + e[ch] * (double)y[k] / 16.0;
        }
        for (int flat = 0; flat <= 1; flat++) {
            ts_clear(&ts);
            ts_add(&ts, &d, x, y, col, !flat);
            spanfx_stream s = ts_view(&ts);
            spanfx_stream_float fl = ts_float(&ts);
            if (spanfx_reference(&d, &s, &fl, rgb, ids, err, sizeof err) != 0) {
                CHECK(0, "%s", err);
                return check_report("test_reference");
            }
            double worst = 0.0;
            int mism = 0;
            for (int j = 0; j < H; j++)
                for (int i = 0; i < W; i++) {
                    if (ids[j * W + i] < 0) {
                        for (int ch = 0; ch < 3; ch++) mism += rgb[(j * W + i) * 3 + ch] != 0.0;
                        continue;
                    }
                    for (int ch = 0; ch < 3; ch++) {
                        double got = rgb[(j * W + i) * 3 + ch];
                        if (flat) {
                            mism += got != col[ch];
                        } else {
                            double want = a[ch] + b[ch] * (i + 0.5) + e[ch] * (j + 0.5);
                            double err_abs = fabs(got - want);
                            if (err_abs > worst) worst = err_abs;
                        }
                    }
                }
            CHECK(mism == 0, "%d channels differ from the flat colour or from 0 outside", mism);
            if (!flat) CHECK(worst < 1e-12, "ramp error %.3g", worst);
        }
    }
    return check_report("test_reference");
}
