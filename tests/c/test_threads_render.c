/* One frame drawn on several threads: a mesh of small flat, Gouraud and Phong triangles in two
 * layers with the depth unit on, over a frame of several bands, rendered on 1 to 4 threads and
 * traced. Every thread count gives the frame, ids, per-primitive events and counters of one
 * thread, and so does the traced path, which draws the whole frame as one band without the
 * threads' own buffers. A round with the scalar loops alone gives them again, and so does a
 * last round with the kernels (the kept band memory reused, its blocks holding the last frame's
 * pixels). This is the threaded renderer's test under ThreadSanitizer: make sanitize builds it
 * with -fsanitize=thread as well as with ASan and UBSan. */
#define _POSIX_C_SOURCE 200809L /* setenv, fork */
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "../../csrc/spanfx.h"
#include "../../rtl_model/engine.h"
#include "../../rtl_model/presence.h"

/* 1000 x 750: bands of 64 rows, twelve of them, more than the threads; a band's colour codes
 * are no whole number of cache lines (its copy to the frame has a tail) */
enum { W = 1000, H = 750, CELL = 9, NX = W / CELL + 1, NY = H / CELL + 1, LAYERS = 2 };
enum { NG = LAYERS * (NX + 1) * (NY + 1), NP = LAYERS * NX * NY * 2, NV = 3 * NP, RUNS = 8 };

/* the grid's vertices, then the stream's (three of its own a triangle) */
static double gx[NG], gy[NG], gz[NG], gcol[NG * 3], gnrm[NG * 3];
static double px[NV], py[NV], pz[NV], pcol[NV * 3], pnrm[NV * 3], pflat[NP * 3];
static int64_t offsets[NP + 1], xq[NV], yq[NV], zq[NV], color_q[NV * 3], normal_q[NV * 3], flat_q[NP * 3];
static uint8_t shading[NP];
static int32_t material[NP];
/* runs 0 to 3: one to four threads with per-primitive events (a Phong block then holds one
 * primitive's runs); 4: traced; 5 to 7: one, two and four threads without events (a block gathers
 * the runs of many primitives) */
static uint16_t rgb[RUNS][W * H * 3], events[RUNS][NP];
static int32_t ids[RUNS][W * H];
static spanfx_counters cnt[RUNS];
/* the first round's frame, for the rounds after it */
static uint16_t rgb0[W * H * 3], events0[NP];
static int32_t ids0[W * H];
static spanfx_counters cnt0;
static const char *const kernels[] = {"SPANFX_SPAN512", "SPANFX_SPAN256", "SPANFX_DEPTH256", "SPANFX_NORM256",
                                      "SPANFX_SHADE256"};

/* n rows of cols values */
static void quantize(const spanfx_design *d, int fmt, int64_t n, int cols, const double *in, int64_t *out)
{
    char err[256];
    uint64_t sat = 0;
    const int rc = spanfx_quantize(d, fmt, n * cols, cols, in, out, &sat, "test mesh", err, sizeof err);
    CHECK(rc == 0, "quantise format %d: %s", fmt, err);
}

static double jitter(void) { return (double)(check_rand() % 1000) / 1000.0 - 0.5; }

/* Two wavy sheets, the second in front of the first over part of the frame and behind it
 * elsewhere (the depth test both passes and fails), jittered so that the triangles have many
 * slopes and cross band boundaries anywhere. */
static void build_mesh(const spanfx_design *d)
{
    int64_t g = 0;
    for (int l = 0; l < LAYERS; l++)
        for (int j = 0; j <= NY; j++)
            for (int i = 0; i <= NX; i++, g++) {
                const double jx = jitter(), jy = jitter();
                gx[g] = fmin(fmax((i + 0.7 * jx) * CELL - 3.0 * l, 0.0), W - 0.01);
                gy[g] = fmin(fmax((j + 0.7 * jy) * CELL + 2.0 * l, 0.0), H - 0.01);
                const double a = gx[g] / W, b = gy[g] / H;
                gz[g] = l == 0 ? 0.5 + 0.25 * sin(6.0 * a) * cos(4.0 * b) : 0.5 + 0.3 * (a - b);
                const double nx = 0.4 * cos(7.0 * a + l), ny = 0.3 * sin(5.0 * b), s = 1.0 / sqrt(nx * nx + ny * ny + 1.0);
                gnrm[3 * g] = nx * s;
                gnrm[3 * g + 1] = ny * s;
                gnrm[3 * g + 2] = s;
                gcol[3 * g] = a;
                gcol[3 * g + 1] = b;
                gcol[3 * g + 2] = 0.5 + 0.5 * sin(9.0 * (a + b) + l);
            }
    int64_t p = 0;
    for (int l = 0; l < LAYERS; l++)
        for (int j = 0; j < NY; j++)
            for (int i = 0; i < NX; i++)
                for (int t = 0; t < 2; t++, p++) {
                    const int64_t v00 = (int64_t)l * (NX + 1) * (NY + 1) + (int64_t)j * (NX + 1) + i;
                    const int64_t tri[2][3] = {{v00, v00 + 1, v00 + NX + 1}, {v00 + 1, v00 + NX + 2, v00 + NX + 1}};
                    offsets[p + 1] = offsets[p] + 3;
                    /* the three shadings in runs: Phong blocks gather runs of one material */
                    const int kind = (i / 7 + j / 5 + l) % 4;
                    shading[p] = (uint8_t)(kind == 3   ? SPANFX_SHADE_FLAT
                                           : kind == 2 ? SPANFX_SHADE_GOURAUD
                                                       : SPANFX_SHADE_PHONG);
                    material[p] = (i / 11) % 2;
                    for (int k = 0; k < 3; k++) {
                        const int64_t s = tri[t][k], v = 3 * p + k;
                        px[v] = gx[s];
                        py[v] = gy[s];
                        pz[v] = gz[s];
                        for (int c = 0; c < 3; c++) {
                            pcol[3 * v + c] = gcol[3 * s + c];
                            pnrm[3 * v + c] = gnrm[3 * s + c];
                        }
                    }
                    for (int c = 0; c < 3; c++) pflat[3 * p + c] = pcol[9 * p + c];
                }
    /* positions in subpixel codes of the pixel coordinates */
    quantize(d, SPANFX_FMT_POSITION, NV, 1, px, xq);
    quantize(d, SPANFX_FMT_POSITION, NV, 1, py, yq);
    quantize(d, SPANFX_FMT_DEPTH, NV, 1, pz, zq);
    quantize(d, SPANFX_FMT_COLOR, NV, 3, pcol, color_q);
    quantize(d, SPANFX_FMT_COLOR, NP, 3, pflat, flat_q);
    quantize(d, SPANFX_FMT_NORMAL, NV, 3, pnrm, normal_q);
}

static int same_run(int a, int b)
{
    return !memcmp(rgb[a], rgb[b], sizeof rgb[a]) && !memcmp(ids[a], ids[b], sizeof ids[a]) &&
           !memcmp(events[a], events[b], sizeof events[a]) && !memcmp(&cnt[a], &cnt[b], sizeof cnt[a]);
}

/* Two callers drawing at once, each on two threads: one has the kept helper threads, the other
 * draws with what it can have (engine.c, frame_threads); both draw run 0's frame. */
typedef struct caller {
    const spanfx_design *d;
    const spanfx_stream *s;
    int run, rc;
} caller;

static void *caller_run(void *arg)
{
    caller *c = arg;
    char err[256];
    for (int k = 0; k < 3 && c->rc == 0; k++)
        c->rc = spanfx_render_threads(c->d, c->s, rgb[c->run], ids[c->run], &cnt[c->run], events[c->run], 2, err,
                                      sizeof err);
    return NULL;
}

static void two_callers(const spanfx_design *d, const spanfx_stream *s)
{
    caller c[2] = {{d, s, 1, 0}, {d, s, 2, 0}};
    pthread_t tid[2];
    for (int k = 0; k < 2; k++) CHECK(pthread_create(&tid[k], NULL, caller_run, &c[k]) == 0, "caller %d", k);
    for (int k = 0; k < 2; k++) pthread_join(tid[k], NULL);
    for (int k = 0; k < 2; k++) {
        CHECK(c[k].rc == 0, "caller %d failed", k);
        CHECK(same_run(0, c[k].run), "caller %d drew another frame than one thread", k);
    }
}

/* A child forked after frames on several threads has none of its parent's helper threads: its
 * frames on several threads make their own, and are the same (a hang is the alarm's) */
static void forked_child(const spanfx_design *d, const spanfx_stream *s)
{
    const pid_t pid = fork();
    CHECK(pid >= 0, "fork");
    if (pid == 0) {
        alarm(60);
        char err[256];
        int ok = 1;
        for (int t = 2; t <= 4 && ok; t++)
            ok = spanfx_render_threads(d, s, rgb[3], ids[3], &cnt[3], events[3], t, err, sizeof err) == 0 &&
                 same_run(0, 3);
        _exit(ok ? 0 : 1);
    }
    int status = 0;
    CHECK(waitpid(pid, &status, 0) == pid, "waitpid");
    CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0, "the forked child's frames on 2 to 4 threads: status %d",
          status);
}

int main(void)
{
    spanfx_design d;
    spanfx_design_set_default(&d);
    d.width = W;
    d.height = H;
    d.depth_test = SPANFX_DEPTH_ON;
    char err[256];
    CHECK(spanfx_design_validate(&d, err, sizeof err) == 0, "design: %s", err);
    build_mesh(&d);
    /* two materials, one light; the same codes as a host would send */
    const double amb[6] = {0.1, 0.08, 0.05, 0.05, 0.1, 0.12}, dif[6] = {0.6, 0.5, 0.4, 0.3, 0.55, 0.6},
                 spe[6] = {0.3, 0.3, 0.3, 0.5, 0.5, 0.5}, l[3] = {0.267261, 0.534522, 0.801784};
    const double h[3] = {0.136083, 0.272166, 0.952579}; /* normalize(l + (0, 0, 1)) */
    int64_t amb_q[6], dif_q[6], spe_q[6], l_q[3], h_q[3];
    quantize(&d, SPANFX_FMT_COLOR, 2, 3, amb, amb_q);
    quantize(&d, SPANFX_FMT_COLOR, 2, 3, dif, dif_q);
    quantize(&d, SPANFX_FMT_COLOR, 2, 3, spe, spe_q);
    quantize(&d, SPANFX_FMT_UNIT, 1, 3, l, l_q);
    quantize(&d, SPANFX_FMT_UNIT, 1, 3, h, h_q);
    const int32_t shin[2] = {24, 96};
    const uint8_t constant = 0;
    spanfx_stream s;
    memset(&s, 0, sizeof s);
    s.n_prims = NP;
    s.n_verts = NV;
    s.prim_offsets = offsets;
    s.prim_shading = shading;
    s.xq = xq;
    s.yq = yq;
    s.zq = zq;
    s.color_q = color_q;
    s.flat_q = flat_q;
    s.normal_q = normal_q;
    s.prim_material = material;
    s.n_materials = 2;
    s.n_lights = 1;
    s.mat_ambient_q = amb_q;
    s.mat_diffuse_q = dif_q;
    s.mat_specular_q = spe_q;
    s.mat_shininess = shin;
    s.light_q = l_q;
    s.half_q = h_q;
    s.light_interp = &constant;

    static const int threads[RUNS] = {1, 2, 3, 4, 0, 1, 2, 4};
    /* round 1 with the scalar loops alone (each kernel off, as its variable allows), the others
     * with the kernels the processor has: every kernel draws the same frame */
    for (int round = 0; round < 3; round++) {
        for (size_t k = 0; k < sizeof kernels / sizeof *kernels; k++) {
            if (round == 1) setenv(kernels[k], "0", 1);
            else unsetenv(kernels[k]);
        }
        for (int r = 0; r < RUNS; r++) {
            memset(rgb[r], 0x5a, sizeof rgb[r]); /* neither a cleared pixel nor a drawn one */
            memset(ids[r], 0x5a, sizeof ids[r]);
            uint16_t *ev = r < 4 ? events[r] : NULL;
            const int rc = threads[r] ? spanfx_render_threads(&d, &s, rgb[r], ids[r], &cnt[r], ev, threads[r], err, sizeof err)
                                      : spanfx_render_traced(&d, &s, rgb[r], ids[r], &cnt[r], err, sizeof err);
            if (!ev) memcpy(events[r], events[0], sizeof events[0]); /* compared where they were counted */
            CHECK(rc == 0, "round %d, run %d: %s", round, r, err);
            if (rc) return check_report("test_threads_render");
        }
        int64_t drawn = 0, flat = 0, phong = 0, bad = 0;
        for (int64_t k = 0; k < (int64_t)W * H; k++) bad += ids[0][k] < -1 || ids[0][k] >= NP;
        CHECK(bad == 0, "round %d: %lld pixels with an id that is no primitive's", round, (long long)bad);
        if (bad) return check_report("test_threads_render");
        for (int64_t k = 0; k < (int64_t)W * H; k++) {
            drawn += ids[0][k] >= 0;
            if (ids[0][k] >= 0) {
                flat += shading[ids[0][k]] == SPANFX_SHADE_FLAT;
                phong += shading[ids[0][k]] == SPANFX_SHADE_PHONG;
            }
        }
        /* the stimulus does what it is for: the frame covered, every shading drawn, depth failures */
        CHECK(drawn > (int64_t)W * H * 9 / 10, "round %d: %lld of %d pixels drawn", round, (long long)drawn, W * H);
        CHECK(flat > 0 && phong > 0 && drawn - flat - phong > 0, "round %d: flat %lld, Phong %lld of %lld", round,
              (long long)flat, (long long)phong, (long long)drawn);
        CHECK(cnt[0].depth_failed > 1000, "round %d: %llu depth failures", round,
              (unsigned long long)cnt[0].depth_failed);
        for (int r = 1; r < RUNS; r++)
            CHECK(same_run(0, r), "round %d: run %d (%d threads) differs from one thread", round, r, threads[r]);
        if (round == 0) {
            memcpy(rgb0, rgb[0], sizeof rgb0);
            memcpy(ids0, ids[0], sizeof ids0);
            memcpy(events0, events[0], sizeof events0);
            cnt0 = cnt[0];
        }
        CHECK(!memcmp(rgb0, rgb[0], sizeof rgb0) && !memcmp(ids0, ids[0], sizeof ids0) &&
                  !memcmp(events0, events[0], sizeof events0) && !memcmp(&cnt0, &cnt[0], sizeof cnt0),
              "round %d draws another frame than round 0", round);
    }
    two_callers(&d, &s);
    forked_child(&d, &s);
    return check_report("test_threads_render");
}
