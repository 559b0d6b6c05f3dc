/* The Phong path through the engine: a triangle with opposite vertex normals (the interpolated
 * normal crosses zero) draws, counts its degenerate pixels and gives them the ambient term;
 * the model stays within a few LSB of the reference elsewhere. Run under the sanitizers too. */
#include <math.h>
#include <stdint.h>

#include "check.h"
#include "stream_util.h"

enum { W = 64, H = 64 };
static uint16_t rgb[W * H * 3];
static int32_t ids[W * H], rids[W * H];
static double ref[W * H * 3];
static test_stream ts;

int main(void)
{
    spanfx_design d;
    spanfx_design_set_default(&d);
    d.width = W;
    d.height = H;
    d.coord_int_bits = 8;
    static const double grey[9] = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
    /* x = 3.5, 59.5, 3.5: the normal's z is +1, -1, +1, zero on column 31's centres */
    int64_t x[3] = {56, 952, 56}, y[3] = {64, 512, 960};
    ts_clear(&ts);
    ts_add(&ts, &d, x, y, grey, 1);
    ts.shading[0] = SPANFX_SHADE_PHONG;
    int64_t one = INT64_C(1) << d.normal_frac_bits;
    int64_t normal_q[9] = {0, 0, one, 0, 0, -one, 0, 0, one};
    double normal[9] = {0, 0, 1, 0, 0, -1, 0, 0, 1};
    int32_t mat = 0, shin = 16;
    int64_t cf = INT64_C(1) << d.color_frac_bits;
    int64_t amb_q[3] = {cf / 4, cf / 8, cf / 16}, dif_q[3] = {cf / 2, cf / 2, cf / 2}, spe_q[3] = {cf / 4, cf / 4, cf / 4};
    double amb[3] = {0.25, 0.125, 0.0625}, dif[3] = {0.5, 0.5, 0.5}, spe[3] = {0.25, 0.25, 0.25};
    int64_t u1 = INT64_C(1) << d.unit_frac_bits;
    int64_t l_q[3] = {0, 0, u1};
    double l[3] = {0, 0, 1};
    spanfx_stream s = ts_view(&ts);
    s.normal_q = normal_q;
    s.prim_material = &mat;
    s.n_materials = 1;
    s.n_lights = 1;
    s.mat_ambient_q = amb_q;
    s.mat_diffuse_q = dif_q;
    s.mat_specular_q = spe_q;
    s.mat_shininess = &shin;
    s.light_q = l_q;
    s.half_q = l_q;
    uint8_t constant = 0;
    s.light_interp = &constant;
    spanfx_stream_float f = ts_float(&ts);
    f.normal = normal;
    f.mat_ambient = amb;
    f.mat_diffuse = dif;
    f.mat_specular = spe;
    f.light = l;
    f.half = l;
    char err[256];
    spanfx_counters c;
    static const int methods[] = {SPANFX_NORM_EXACT, SPANFX_NORM_NONE, SPANFX_NORM_TAYLOR1, SPANFX_NORM_TAYLOR2,
                                  SPANFX_NORM_LUT, SPANFX_NORM_LUT_LERP, SPANFX_NORM_LUT_NR};
    for (int m = 0; m < 7; m++) {
        d.norm_method = methods[m];
        int rc = spanfx_render(&d, &s, rgb, ids, &c, err, sizeof err);
        CHECK(rc == 0, "render: %s", err);
        CHECK(c.norm_degenerate > 0, "method %d: degenerate pixels counted (%llu)", m,
              (unsigned long long)c.norm_degenerate);
        int ambient = 0;
        for (int j = 0; j < H; j++) {
            int k = j * W + 31;
            if (ids[k] >= 0 && rgb[k * 3] == 64 && rgb[k * 3 + 1] == 32 && rgb[k * 3 + 2] == 16) ambient++;
        }
        CHECK((uint64_t)ambient == c.norm_degenerate, "method %d: %d ambient pixels in column 31, %llu degenerate", m,
              ambient, (unsigned long long)c.norm_degenerate);
    }
    d.norm_method = SPANFX_NORM_EXACT;
    spanfx_render(&d, &s, rgb, ids, &c, err, sizeof err);
    CHECK(spanfx_reference(&d, &s, &f, ref, rids, err, sizeof err) == 0, "reference: %s", err);
    int worst = 0;
    for (int k = 0; k < W * H; k++) {
        if (ids[k] < 0 || k % W == 31) continue;
        for (int ch = 0; ch < 3; ch++) {
            double want = floor(fmin(fmax(ref[k * 3 + ch], 0.0), 1.0) * 255.0 + 0.5);
            int e = (int)fabs((double)rgb[k * 3 + ch] - want);
            if (e > worst) worst = e;
        }
    }
    CHECK(worst <= 2, "exact normaliser beside the zero crossing: %d LSB", worst);
    /* a material index outside the table is a stream error, not a crash */
    mat = 1;
    CHECK(spanfx_render(&d, &s, rgb, ids, &c, err, sizeof err) != 0, "bad material index rejected");
    return check_report("test_phong");
}
