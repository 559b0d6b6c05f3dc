/* Convex polygons by the scanline method: coverage identical to the reference's edge functions
 * on random convex polygons full of ties, colours within 1 LSB of the exact bilinear value, and
 * the result depends on the polygon's orientation (not rotationally invariant). */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "stream_util.h"

enum { W = 64, H = 64, MAXV = 12 };

static uint16_t rgb[W * H * 3];
static int32_t ids[W * H], rids[W * H];
static double ref[W * H * 3];

typedef struct poly_stream {
    int64_t offsets[2], xq[MAXV], yq[MAXV], color_q[MAXV * 3], flat_q[3];
    uint8_t shading[1];
    double color[MAXV * 3], flat[3];
} poly_stream;

static spanfx_stream view(poly_stream *t, int n)
{
    spanfx_stream s;
    memset(&s, 0, sizeof s);
    t->offsets[0] = 0;
    t->offsets[1] = n;
    s.n_prims = 1;
    s.n_verts = n;
    s.prim_offsets = t->offsets;
    s.prim_shading = t->shading;
    s.xq = t->xq;
    s.yq = t->yq;
    s.color_q = t->color_q;
    s.flat_q = t->flat_q;
    return s;
}

static int compare(const spanfx_design *d, poly_stream *t, int n, int *worst, int *mism, int *covered)
{
    char err[256];
    spanfx_stream s = view(t, n);
    spanfx_stream_float f;
    memset(&f, 0, sizeof f);
    f.color = t->color;
    f.flat = t->flat;
    spanfx_counters c;
    if (spanfx_render(d, &s, rgb, ids, &c, err, sizeof err) != 0) { printf("render: %s\n", err); return -1; }
    if (spanfx_reference(d, &s, &f, ref, rids, err, sizeof err) != 0) { printf("ref: %s\n", err); return -1; }
    for (int k = 0; k < W * H; k++) {
        *mism += ids[k] != rids[k];
        if (ids[k] < 0 || rids[k] < 0) continue;
        (*covered)++;
        for (int ch = 0; ch < 3; ch++) {
            int want = (int)floor(fmin(fmax(ref[k * 3 + ch], 0.0), 1.0) * 255.0 + 0.5);
            int e = abs((int)rgb[k * 3 + ch] - want);
            if (e > *worst) *worst = e;
        }
    }
    return 0;
}

int main(void)
{
    spanfx_design d;
    spanfx_design_set_default(&d);
    d.width = W;
    d.height = H;
    d.coord_int_bits = 8;
    static poly_stream t;
    int worst = 0, mism = 0, covered = 0, runs = 0;
    for (int trial = 0; trial < 400; trial++) {
        int n = 4 + (int)(check_rand() % 8);
        double cx = 32 + (double)(check_rand() % 9) - 4, cy = 32 + (double)(check_rand() % 9) - 4;
        double rx = 6 + (double)(check_rand() % 30), ry = 6 + (double)(check_rand() % 30);
        double ang[MAXV];
        for (int k = 0; k < n; k++) ang[k] = 2 * 3.14159265358979 * ((double)k + 0.4 * (double)(check_rand() % 100) / 100.0) / n;
        int grid = 1 << (check_rand() % 5);  /* coarse grids put vertices and centres on edges */
        for (int k = 0; k < n; k++) {
            int64_t x = (int64_t)llround((cx + rx * cos(ang[k])) * 16.0), y = (int64_t)llround((cy + ry * sin(ang[k])) * 16.0);
            t.xq[k] = x / grid * grid;
            t.yq[k] = y / grid * grid;
            for (int ch = 0; ch < 3; ch++) {
                t.color[k * 3 + ch] = (double)(check_rand() % 4096) / 4096.0;
                t.color_q[k * 3 + ch] = (int64_t)(t.color[k * 3 + ch] * 4096.0);
            }
        }
        t.shading[0] = trial % 5 ? SPANFX_SHADE_GOURAUD : SPANFX_SHADE_FLAT;
        for (int ch = 0; ch < 3; ch++) {
            t.flat[ch] = t.color[ch];
            t.flat_q[ch] = t.color_q[ch];
        }
        char err[256];
        spanfx_stream s = view(&t, n);
        if (spanfx_stream_check(&d, &s, err, sizeof err) != 0) continue;  /* snapping broke convexity */
        if (compare(&d, &t, n, &worst, &mism, &covered) != 0) { CHECK(0, "run failed"); break; }
        runs++;
    }
    CHECK(runs > 300, "only %d convex polygons survived snapping", runs);
    CHECK(mism == 0, "%d pixels where model and reference coverage differ", mism);
    CHECK(worst <= 1, "polygon colours %d LSB from the bilinear reference", worst);
    CHECK(covered > 100000, "covered %d", covered);

    /* Not rotationally invariant: the same quad, one corner white and three black, axis-aligned
     * and turned 45 degrees about its centre (the pixel centre 32.5, 32.5). Axis-aligned, the
     * centre is the mean of the corners (a quarter of white); turned, the scanline through the
     * centre meets the left and right corners, both black, so the centre is black. The model
     * follows the reference in both. */
    static const double sq[4][2] = {{16.5, 16.5}, {48.5, 16.5}, {48.5, 48.5}, {16.5, 48.5}};
    static const double dm[4][2] = {{32.5, 16.5}, {48.5, 32.5}, {32.5, 48.5}, {16.5, 32.5}};
    int centre[2];
    for (int rot = 0; rot < 2; rot++) {
        for (int k = 0; k < 4; k++) {
            t.xq[k] = (int64_t)llround((rot ? dm : sq)[k][0] * 16.0);
            t.yq[k] = (int64_t)llround((rot ? dm : sq)[k][1] * 16.0);
            for (int ch = 0; ch < 3; ch++) {
                t.color[k * 3 + ch] = k == 0 ? 1.0 : 0.0;
                t.color_q[k * 3 + ch] = k == 0 ? 4095 : 0;
            }
        }
        t.shading[0] = SPANFX_SHADE_GOURAUD;
        int w2 = 0, m2 = 0, c2 = 0;
        compare(&d, &t, 4, &w2, &m2, &c2);
        CHECK(w2 <= 1 && m2 == 0, "quad rot %d: %d LSB, %d mismatches", rot, w2, m2);
        centre[rot] = rgb[(32 * W + 32) * 3];
    }
    CHECK(abs(centre[0] - 64) <= 1 && centre[1] <= 1, "centre of the axis-aligned quad %d (64 expected), of the "
          "turned one %d (0 expected)", centre[0], centre[1]);
    return check_report("test_polygon");
}
