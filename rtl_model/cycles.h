/* cycles.h: the cycle model: what each unit costs and how the frame total is composed.
 *
 * Units and their busy cycles (ci = coord_int_bits, P = pixels_per_clock, ch = 3 attribute
 * channels for Gouraud, 0 for flat):
 *   setup      setup_cycles (vertex sort, deltas, area)
 *              + 2 (ci + 2) for the edge dividers: three restoring dividers, one per edge, work
 *                in parallel; each produces the start quotient and the step quotient of its
 *                edge, ci + 2 quotient bits each, one bit per cycle
 *              + for Gouraud: the reciprocal (recip.h: rf + 2 exact, 1 + 2 n Newton-Raphson)
 *                and 2 ch gradient products on one multiplier, one per cycle.
 *   recip      its own latency per Gouraud triangle (also included in setup's figure above,
 *              since setup waits for it).
 *   edge_walk  scanline_cycles per visible scanline, plus 1 + ch at the start of each left edge
 *              (the prestep multiply-add of each channel).
 *   span_dda   ceil(n / P) per span of n visible pixels: P adder lanes per channel.
 *   output     ceil(n / P) per span: the quantiser runs beside the span DDA, one pixel per lane.
 *   persp      interp = perspective (persp.h): setup adds one product per vertex and attribute
 *              channel (a q, on setup's multiplier) and q is one more channel everywhere; the
 *              divider costs ceil(n / P) per span (exact, recip: pipelined) or, subdivide,
 *              max(ceil(n / P), (D + 1 when the last segment is short) (di + f + 2)) for D
 *              exact points, which sets the span's cycles when it is the larger; its pipeline
 *              depth (spanfx_persp_latency) adds to the fill.
 *
 * Convex polygons (polygon.h): setup as above without the triangle's gradients, plus per edge
 * one reciprocal and ch products; every scanline also needs one reciprocal (the span width) and
 * ch products before its span starts, so a polygon scanline costs
 * max(scanline_cycles + recip + ch, span cycles).
 *
 * Composition. The edge walker and the span DDA are decoupled by a one-span FIFO, so a
 * scanline costs max(walker cycles, span cycles). A triangle's raster time is the sum over its
 * scanlines (the left-edge start cost added to its scanline). With setup_overlap, setup of
 * triangle k+1 runs while triangle k is rasterised (a one-entry setup FIFO):
 *     total = setup_0 + sum_k max(raster_k, setup_{k+1}) + raster_last + fill
 * without it, total = sum_k (setup_k + raster_k) + fill, with fill the pipeline fill below.
 * Degenerate triangles cost their setup and nothing else. Frame time = total / clock.
 */
#ifndef SPANFX_CYCLES_H
#define SPANFX_CYCLES_H

#include <stdint.h>

#include "counters.h"
#include "design.h"
#include "recip.h"

/* Pipeline fill once per frame: from a span taken to its first framebuffer write, through the
 * span sequencer, the span DDA's register and the output quantiser (3). Every other unit present
 * in the pixel pipeline adds its depth, because a pixel passes its registers even when the unit
 * has nothing to do for it (a Gouraud pixel through a forced normaliser): a pipelined normaliser
 * and power unit their pipeline depth (spanfx_norm_latency, spanfx_power_latency for the largest
 * exponent), an iterative one its multiplies in sequence (spanfx_norm_cycles, spanfx_power_cycles
 * unpipelined), the shader 2 (dot products, then the colour sum), the depth unit 1. These are the
 * RTL's (rtl_model/verilog/spanfx_pixel_top.v): tests/test_rtl.py measures its latency on every
 * golden set against spanfx_pipeline_fill. The perspective divider adds its latency (persp.h), the
 * wider accumulators' when colours and normals differ; it has no RTL. */
#define SPANFX_PIPE_LATENCY 3
#define SPANFX_SHADER_DEPTH 2
#define SPANFX_DEPTH_DEPTH 1

/* Frame composition state. */
typedef struct spanfx_cycle_acc {
    int overlap;
    uint64_t total;
    uint64_t pending_raster;   /* raster cycles of the previous primitive, not yet composed */
    int have_pending;
} spanfx_cycle_acc;

uint64_t spanfx_cycles_setup(const spanfx_design *d, const spanfx_recip_unit *r, int channels);

static inline uint64_t spanfx_cycles_span(int64_t n, int lanes)
{
    return lanes == 1 ? (uint64_t)n : (uint64_t)((n + lanes - 1) / lanes); /* a divide costs a dozen pixels' adds */
}

void spanfx_cycles_begin(spanfx_cycle_acc *a, const spanfx_design *d);
/* One primitive: its setup and raster cycles. */
void spanfx_cycles_add(spanfx_cycle_acc *a, uint64_t setup, uint64_t raster);
/* Composes the last primitive and adds the pipeline fill (fill cycles). */
uint64_t spanfx_cycles_end(spanfx_cycle_acc *a, uint64_t fill);

#endif
