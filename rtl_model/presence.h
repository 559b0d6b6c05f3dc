/* presence.h: which units and datapaths the chip has for a stream and a design point.
 *
 * The chip is built for what the stream needs, unless the design forces a unit in:
 *   reciprocal and gradients   Gouraud or Phong primitives
 *   normaliser and shader      Phong primitives, or force_normalise (or force_power)
 *   power unit                 a Phong material with a specular colour, or force_power
 *   L and H channels           per light whose vectors vary (point light or local viewer)
 *   depth unit                 depth_test on; with auto, when two primitives cover a common
 *                              pixel centre (spanfx_stream_overlaps); off never
 *   colour channels            1 for a grey stream (every colour it carries has r = g = b:
 *                              vertex colours of Gouraud, flat colours of flat and materials of
 *                              Phong primitives), else 3; force_rgb keeps 3
 *   position bits              spanfx_coord_int_bits (design.h): from the resolution when auto
 *   perspective divider        interp = perspective and Gouraud or Phong primitives (persp.h)
 * Area (area.h), cycles (cycles.h) and the engine all read this one description, so a unit the
 * stream does not need costs nothing, and the reference resolves visibility by exact depth when,
 * and only when, the chip has a depth unit. A forced unit never changes an image (tests/test_area.py).
 */
#ifndef SPANFX_PRESENCE_H
#define SPANFX_PRESENCE_H

#include "design.h"
#include "engine.h"

typedef enum spanfx_depth_mode { SPANFX_DEPTH_OFF = 0, SPANFX_DEPTH_ON = 1, SPANFX_DEPTH_AUTO = 2 } spanfx_depth_mode;

typedef struct spanfx_presence {
    int interpolated;    /* Gouraud or Phong primitives: reciprocal and gradients */
    int phong;           /* Phong primitives (or force_normalise, force_power): normaliser, shader */
    int specular;        /* a Phong material with a specular colour (or force_power): power unit */
    int interp_lights;   /* lights whose L and H are interpolated */
    int n_lights;        /* lights of the shader */
    int max_shininess;   /* largest exponent (squaring: its multiplies) */
    int depth;           /* the depth unit */
    int overlap;         /* depth_test auto: 1 when primitives overlap, 0 when not; -1 not asked */
    int color_channels;  /* 1 (grey stream) or 3 */
    int grey;            /* the stream carries only grey colours */
    int persp;           /* interp = perspective with interpolated primitives: the divider and the 1/w channel */
} spanfx_presence;

/* Fills p for the stream and design. The stream must have passed spanfx_stream_check. */
void spanfx_chip_presence(const spanfx_design *d, const spanfx_stream *s, spanfx_presence *p);

/* 1 when two primitives of the stream cover a common pixel centre on screen, by the edge
 * walker's own coverage (top-left rule, so primitives that only share an edge or a vertex do
 * not overlap); 0 when none do; -1 when memory for the coverage bitmap (one bit per pixel)
 * cannot be had. */
int spanfx_stream_overlaps(const spanfx_design *d, const spanfx_stream *s);

#endif
