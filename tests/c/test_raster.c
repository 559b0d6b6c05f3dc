/* Rasterisation: the model's coverage against the reference's edge functions on random
 * triangles full of ties, the fill rule on shared edges and closed fans, and the accuracy of
 * the Gouraud path against the reference. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "check.h"
#include "stream_util.h"

enum { W = 64, H = 48 };

static uint16_t rgb[W * H * 3];
static int32_t id_model[W * H], id_ref[W * H];
static double ref_rgb[W * H * 3];
static test_stream ts;

static spanfx_design small_design(int sp)
{
    spanfx_design d;
    spanfx_design_set_default(&d);
    d.width = W;
    d.height = H;
    d.subpixel_bits = sp;
    d.coord_int_bits = 8;
    return d;
}

static int run_both(const spanfx_design *d, spanfx_counters *c)
{
    char err[256];
    spanfx_stream s = ts_view(&ts);
    spanfx_stream_float fl = ts_float(&ts);
    if (spanfx_render(d, &s, rgb, id_model, c, err, sizeof err) != 0) {
        printf("render: %s\n", err);
        return -1;
    }
    if (spanfx_reference(d, &s, &fl, ref_rgb, id_ref, err, sizeof err) != 0) {
        printf("reference: %s\n", err);
        return -1;
    }
    return 0;
}

/* Random triangles on coarse grids (many vertices and centres on edges), partly off-screen. */
static void test_coverage_random(void)
{
    static const double grey[9] = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
    for (int sp = 0; sp <= 8; sp += 2) {
        spanfx_design d = small_design(sp);
        int mismatches = 0;
        for (int trial = 0; trial < 300; trial++) {
            ts_clear(&ts);
            int64_t grid = (int64_t)1 << (check_rand() % (unsigned)(sp + 2));
            int64_t x[3], y[3];
            for (int k = 0; k < 3; k++) {
                x[k] = ((int64_t)(check_rand() % (unsigned)((W + 16) << sp)) - (8 << sp)) / grid * grid;
                y[k] = ((int64_t)(check_rand() % (unsigned)((H + 16) << sp)) - (8 << sp)) / grid * grid;
            }
            ts_add(&ts, &d, x, y, grey, 1);
            spanfx_counters c;
            if (run_both(&d, &c) != 0) { CHECK(0, "run failed"); return; }
            for (int i = 0; i < W * H; i++) mismatches += id_model[i] != id_ref[i];
        }
        CHECK(mismatches == 0, "sp=%d: %d pixels where model and reference coverage differ", sp, mismatches);
    }
}

/* Counts how often each pixel is written when each triangle is drawn alone. */
static void hits_of(const spanfx_design *d, test_stream *all, int *hits)
{
    memset(hits, 0, sizeof(int) * W * H);
    test_stream *one = malloc(sizeof *one);
    for (int64_t p = 0; p < all->n; p++) {
        ts_clear(one);
        ts_add(one, d, all->xq + p * 3, all->yq + p * 3, all->color + p * 9, 1);
        spanfx_stream s = ts_view(one);
        spanfx_counters c;
        char err[256];
        spanfx_render(d, &s, rgb, id_model, &c, err, sizeof err);
        for (int i = 0; i < W * H; i++) hits[i] += id_model[i] >= 0;
    }
    free(one);
}

static void test_shared_edge(void)
{
    static const double grey[9] = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
    static int hits[W * H];
    spanfx_design d = small_design(4);
    for (int trial = 0; trial < 200; trial++) {
        /* A quad split along a random diagonal; its four corners random (convex or not). */
        int64_t px[4], py[4];
        for (int k = 0; k < 4; k++) {
            px[k] = (int64_t)(check_rand() % (W << 4));
            py[k] = (int64_t)(check_rand() % (H << 4));
            if (trial % 2) { px[k] &= ~INT64_C(15); py[k] &= ~INT64_C(15); }
        }
        ts_clear(&ts);
        int64_t x0[3] = {px[0], px[1], px[2]}, y0[3] = {py[0], py[1], py[2]};
        int64_t x1[3] = {px[0], px[2], px[3]}, y1[3] = {py[0], py[2], py[3]};
        ts_add(&ts, &d, x0, y0, grey, 1);
        ts_add(&ts, &d, x1, y1, grey, 1);
        hits_of(&d, &ts, hits);
        /* The two triangles meet only along the diagonal 0-2 when 1 and 3 lie on opposite sides
         * of it; then no pixel may be hit twice. */
        int64_t s1 = (px[2] - px[0]) * (py[1] - py[0]) - (py[2] - py[0]) * (px[1] - px[0]);
        int64_t s3 = (px[2] - px[0]) * (py[3] - py[0]) - (py[2] - py[0]) * (px[3] - px[0]);
        if ((s1 > 0 && s3 < 0) || (s1 < 0 && s3 > 0)) {
            int doubles = 0;
            for (int i = 0; i < W * H; i++) doubles += hits[i] > 1;
            CHECK(doubles == 0, "trial %d: %d pixels drawn twice on a shared edge", trial, doubles);
        }
    }
}

/* A closed fan of n triangles around a centre covering a convex polygon: every pixel centre
 * strictly inside the polygon is drawn exactly once, none twice, none outside. */
static void test_fan(void)
{
    static int hits[W * H];
    spanfx_design d = small_design(4);
    const double grey[9] = {0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3};
    for (int n = 3; n <= 24; n += 3) {
        for (int variant = 0; variant < 2; variant++) {
            int64_t cx = (32 << 4) + (variant ? 8 : 0), cy = (24 << 4) + (variant ? 8 : 0);
            int64_t vx[32], vy[32];
            for (int k = 0; k < n; k++) {
                double a = 2.0 * 3.14159265358979 * k / n + 0.1 * variant;
                vx[k] = cx + (int64_t)lround(20.0 * 16.0 * cos(a));
                vy[k] = cy + (int64_t)lround(20.0 * 16.0 * sin(a));
            }
            ts_clear(&ts);
            for (int k = 0; k < n; k++) {
                int64_t x[3] = {cx, vx[k], vx[(k + 1) % n]}, y[3] = {cy, vy[k], vy[(k + 1) % n]};
                ts_add(&ts, &d, x, y, grey, 1);
            }
            hits_of(&d, &ts, hits);
            int doubles = 0, holes = 0;
            for (int j = 0; j < H; j++)
                for (int i = 0; i < W; i++) {
                    int64_t qx = (2 * i + 1) * 8, qy = (2 * j + 1) * 8; /* centre in subpixel units */
                    int inside = 1;
                    for (int k = 0; k < n; k++) {
                        int64_t ax = vx[k], ay = vy[k], bx = vx[(k + 1) % n], by = vy[(k + 1) % n];
                        int64_t e = (bx - ax) * (qy - ay) - (by - ay) * (qx - ax);
                        if (e <= 0) inside = 0;
                    }
                    if (hits[j * W + i] > 1) doubles++;
                    if (inside && hits[j * W + i] != 1) holes++;
                }
            CHECK(doubles == 0 && holes == 0, "fan n=%d variant %d: %d double hits, %d holes", n, variant, doubles,
                  holes);
        }
    }
}

/* Gouraud accuracy: random colourful triangles; the 8-bit model output within one LSB of the
 * correctly rounded reference everywhere, and mostly exact. Slivers whose gradient exceeds
 * the register (setup.h) are excluded here but must be counted as setup saturation. */
static void test_gouraud_accuracy(void)
{
    spanfx_design d = small_design(4);
    int64_t worst = 0, total = 0, exact = 0, saturated = 0;
    for (int trial = 0; trial < 2000; trial++) {
        ts_clear(&ts);
        int64_t x[3], y[3];
        double col[9];
        for (int k = 0; k < 3; k++) {
            x[k] = (int64_t)(check_rand() % (W << 4));
            y[k] = (int64_t)(check_rand() % (H << 4));
        }
        for (int k = 0; k < 9; k++) col[k] = (double)(check_rand() % 4096) / 4096.0;
        ts_add(&ts, &d, x, y, col, 1);
        spanfx_counters c;
        if (run_both(&d, &c) != 0) { CHECK(0, "run failed"); return; }
        if (c.sat[SPANFX_UNIT_SETUP] > 0) { saturated++; continue; }
        for (int i = 0; i < W * H; i++) {
            if (id_model[i] < 0) continue;
            for (int ch = 0; ch < 3; ch++) {
                double v = ref_rgb[i * 3 + ch];
                int64_t want = (int64_t)floor(v * 255.0 + 0.5);
                int64_t e = (int64_t)rgb[i * 3 + ch] - want;
                if (e < 0) e = -e;
                if (e > worst) worst = e;
                exact += e == 0;
                total++;
            }
        }
    }
    CHECK(worst <= 1, "Gouraud max error %lld LSB", (long long)worst);
    CHECK(saturated < 40, "%lld of 2000 random triangles saturated a gradient", (long long)saturated);
    /* A sliver: colour 0 to 1 across a sixteenth of a pixel needs a gradient of 16 per pixel,
     * beyond sQ2.f: it must saturate and be counted. */
    d.dda_int_bits = 2;
    ts_clear(&ts);
    int64_t sx[3] = {10 << 4, (10 << 4) + 1, 10 << 4}, sy[3] = {0, 20 << 4, 40 << 4};
    double scol[9] = {0, 0, 0, 1, 1, 0.75, 0, 0, 0}; /* not grey: all three channels present */
    ts_add(&ts, &d, sx, sy, scol, 1);
    spanfx_counters c;
    run_both(&d, &c);
    CHECK(c.sat[SPANFX_UNIT_SETUP] >= 3, "sliver gradient saturation counted (%llu)",
          (unsigned long long)c.sat[SPANFX_UNIT_SETUP]);
    CHECK(total > 10000 && (double)exact / (double)total > 0.98, "exact fraction %.4f of %lld",
          (double)exact / (double)total, (long long)total);
}

/* Counters: cycles and pixels follow the documented model. */
static void test_counters(void)
{
    spanfx_design d = small_design(4);
    static const double grey[9] = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
    ts_clear(&ts);
    /* Axis-aligned right triangle, corners on pixel corners: covers rows 0..15 */
    int64_t x[3] = {0, 32 << 4, 0}, y[3] = {0, 0, 16 << 4};
    ts_add(&ts, &d, x, y, grey, 0);
    spanfx_counters c;
    if (run_both(&d, &c) != 0) { CHECK(0, "run failed"); return; }
    int64_t covered = 0;
    for (int i = 0; i < W * H; i++) covered += id_ref[i] >= 0;
    CHECK((int64_t)c.pixels_shaded == covered, "pixels_shaded %llu vs %lld", (unsigned long long)c.pixels_shaded,
          (long long)covered);
    CHECK(c.scanlines == 16 && c.spans == 16, "scanlines %llu spans %llu", (unsigned long long)c.scanlines,
          (unsigned long long)c.spans);
    CHECK(c.busy[SPANFX_UNIT_RECIP] == 0, "flat triangle uses no reciprocal");
    uint64_t setup = (uint64_t)d.setup_cycles + 2u * (uint64_t)(d.coord_int_bits + 2);
    CHECK(c.busy[SPANFX_UNIT_SETUP] == setup, "setup cycles %llu", (unsigned long long)c.busy[SPANFX_UNIT_SETUP]);
    /* One primitive: setup + raster + latency. Row j's right edge crosses its centre at
     * x = 31 - 2j, so its span has 31 - 2j pixels at one pixel per clock; the left edge's
     * start load costs 1 + 0 channels. */
    uint64_t raster = 1;
    for (int r = 0; r < 16; r++) raster += (uint64_t)(31 - 2 * r);
    CHECK((int64_t)c.busy[SPANFX_UNIT_SPAN_DDA] == covered, "span busy");
    CHECK(c.cycles_total == setup + raster + 3, "total %llu vs %llu", (unsigned long long)c.cycles_total,
          (unsigned long long)(setup + raster + 3));
    d.pixels_per_clock = 4;
    run_both(&d, &c);
    uint64_t span4 = 0;
    for (int r = 0; r < 16; r++) span4 += (uint64_t)((31 - 2 * r + 3) / 4);
    CHECK(c.busy[SPANFX_UNIT_SPAN_DDA] == span4, "4 lanes: %llu vs %llu", (unsigned long long)c.busy[SPANFX_UNIT_SPAN_DDA],
          (unsigned long long)span4);
    /* degenerate triangle: counted, draws nothing */
    ts_clear(&ts);
    int64_t xd[3] = {0, 16, 32}, yd[3] = {0, 16, 32};
    ts_add(&ts, &d, xd, yd, grey, 1);
    run_both(&d, &c);
    CHECK(c.prims_degenerate == 1 && c.pixels_shaded == 0, "degenerate");
}

int main(void)
{
    test_coverage_random();
    test_shared_edge();
    test_fan();
    test_gouraud_accuracy();
    test_counters();
    return check_report("test_raster");
}
