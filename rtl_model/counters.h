/* counters.h: the one counters struct every unit reports into.
 *
 * busy[u] is the number of cycles unit u was doing work (see cycles.h for how each unit
 * counts); sat[u] and wrap[u] count narrowings of unit u whose value did not fit its format,
 * saturated or wrapped. The engine composes the frame total from the per-primitive figures.
 */
#ifndef SPANFX_COUNTERS_H
#define SPANFX_COUNTERS_H

#include <stdint.h>

typedef enum spanfx_unit {
    SPANFX_UNIT_INPUT = 0,   /* host-side quantiser of the engine input stream (not a chip unit) */
    SPANFX_UNIT_SETUP,       /* edge setup and attribute gradients */
    SPANFX_UNIT_RECIP,       /* reciprocal unit used by setup */
    SPANFX_UNIT_EDGE_WALK,   /* scanline DDA along the left and right edges */
    SPANFX_UNIT_SPAN_DDA,    /* incremental attribute adders across each span */
    SPANFX_UNIT_NORMALISE,   /* approximate 1/sqrt(N.N) and scaling of the normal (Phong) */
    SPANFX_UNIT_SHADER,      /* ambient + diffuse + specular per pixel (Phong) */
    SPANFX_UNIT_POWER,       /* specular power x^n (Phong) */
    SPANFX_UNIT_DEPTH,       /* z compare and z-buffer write (depth.h) */
    SPANFX_UNIT_OUTPUT,      /* output quantiser */
    SPANFX_UNIT_PERSP,       /* perspective divider: a/w over 1/w per pixel (persp.h) */
    SPANFX_UNIT_COUNT
} spanfx_unit;

typedef struct spanfx_counters {
    uint64_t busy[SPANFX_UNIT_COUNT];
    uint64_t sat[SPANFX_UNIT_COUNT];
    uint64_t wrap[SPANFX_UNIT_COUNT];
    uint64_t cycles_total;      /* frame cycles, composed as documented in cycles.h */
    uint64_t prims_in;          /* primitives in the stream */
    uint64_t prims_drawn;       /* primitives that produced at least one span */
    uint64_t prims_degenerate;  /* zero-area primitives, rejected by setup */
    uint64_t scanlines;         /* scanlines walked (inside the screen) */
    uint64_t spans;             /* non-empty spans */
    uint64_t pixels_shaded;     /* pixel writes, overdraw included */
    uint64_t norm_degenerate;   /* Phong pixels whose N.N was below one LSB: ambient only */
    uint64_t depth_failed;      /* fragments the depth test discarded */
} spanfx_counters;

const char *spanfx_unit_name(int unit);

/* Every count goes through SPANFX_COUNT (lvalue += n). A build with -DSPANFX_NO_COUNTERS
 * compiles the busy, saturation, wrap and event counts out, n unevaluated, so that `make bench`
 * can measure what counting costs (build/libspanfx_nocount.so); the clamps and wraps themselves
 * stay, so the images are the same (tests/test_counters_off.py). The frame's cycle total, a
 * per-primitive composition (cycles.h), stays in both builds. */
#ifdef SPANFX_NO_COUNTERS
#define SPANFX_COUNT(lvalue, n) ((void)sizeof((lvalue) += (n))) /* not evaluated */
#else
#define SPANFX_COUNT(lvalue, n) ((void)((lvalue) += (n)))
#endif

#endif
