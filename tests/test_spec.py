"""Figures from the specifications, counted by hand: the cycle model of one frame
(rtl_model/cycles.h) with setup overlap on and off, the area of one design (rtl_model/area.h),
and end-to-end frames whose codes follow from the shader's contract (rtl_model/shader.h): N.L
exactly 0, and a normal longer than 1."""

from pathlib import Path

import numpy as np
import pytest

from pyharness import design as design_mod
from pyharness import metrics
from pyharness.geometry import ScreenPrims
from pyharness.render import run_both
from pyharness.stream import quantise


def halves(shading: int, grey: bool) -> ScreenPrims:
    """An 8 x 8 pixel square at the origin of a 16 x 16 frame, split along its anti-diagonal into
    A = (0,0) (8,0) (0,8) and B = (8,0) (8,8) (0,8), at whole-pixel positions."""
    x = np.array([0.0, 8.0, 0.0, 8.0, 8.0, 0.0])
    y = np.array([0.0, 0.0, 8.0, 0.0, 8.0, 8.0])
    col = np.full((6, 3), 0.5) if grey else np.tile([0.2, 0.5, 0.8], (6, 1))
    return ScreenPrims(16, 16, np.array([0, 3, 6]), np.full(2, shading, np.uint8), x, y, np.full(6, 0.5), col,
                       col[:2].copy(), np.tile([0.0, 0.0, 1.0], (6, 1)))


def run(prims, design, with_stream=False):
    d = design_mod.resolve({"width": prims.width, "height": prims.height}, design)
    ds = design_mod.to_struct(d)
    stream = quantise(d, prims, ds)
    r = run_both(ds, stream, prims.width, prims.height)
    return (d, r, stream) if with_stream else (d, r)


# By hand, from cycles.h, for the two halves at 16 x 16 (coord_int_bits auto: 8):
#   spans: A covers 7, 6, .., 1 pixels on rows 0..6 and none on row 7 (the centre x + y = 8 is on
#   its right edge); B covers 1, 2, .., 8 on rows 0..7 (its left edge takes the centre)
#   setup      setup_cycles 4 + edge dividers 2 (8 + 2) = 24; Gouraud adds the exact
#              reciprocal (24 + 2) and 2 ch gradient products
#   raster A   a left-edge load 1 + ch, then per row max(scanline_cycles 1, span): 1..7 and 1 = 29
#   raster B   1 + ch + (1 + .. + 8) = 37 + ch
#   total      overlap:    setup + max(raster A, setup) + raster B + fill 3
#              no overlap: 2 setup + raster A + raster B + fill 3
@pytest.mark.parametrize("shading, grey, setup, load", [(0, True, 24, 1), (1, True, 24 + 26 + 2, 2),
                                                         (1, False, 24 + 26 + 6, 4)])
def test_cycles_of_a_hand_counted_frame(shading, grey, setup, load):
    ra, rb = load + 29, load + 36
    for overlap, total in ((True, setup + max(ra, setup) + rb + 3), (False, 2 * setup + ra + rb + 3)):
        d, r = run(halves(shading, grey), {"setup_overlap": overlap})
        c = r.counters
        assert d["coord_int_bits"] == "auto" and design_mod.coord_int_bits(d) == 8
        assert c["cycles_total"] == total, (overlap, c["cycles_total"], total)
        assert c["busy"]["setup"] == 2 * setup
        assert c["busy"]["edge_walk"] == 16 + 2 * load       # 8 scanlines each, two left-edge loads
        assert c["busy"]["span_dda"] == c["busy"]["output"] == 28 + 36
        assert c["spans"] == 7 + 8 and c["scanlines"] == 16 and c["pixels_shaded"] == 64
        assert c["busy"]["recip"] == (26 * 2 if shading else 0)


def test_pixels_per_clock_and_scanline_cycles_by_hand():
    # 4 lanes: a span of n pixels takes ceil(n / 4); scanline_cycles 2 raises short rows to 2
    d, r = run(halves(0, True), {"pixels_per_clock": 4, "scanline_cycles": 2, "setup_overlap": False})
    rows_a = [max(2, -(-n // 4)) for n in (7, 6, 5, 4, 3, 2, 1, 0)]
    rows_b = [max(2, -(-n // 4)) for n in range(1, 9)]
    assert r.counters["cycles_total"] == 2 * 24 + (1 + sum(rows_a)) + (1 + sum(rows_b)) + 3
    assert r.counters["busy"]["span_dda"] == sum(-(-n // 4) for n in (7, 6, 5, 4, 3, 2, 1)) + sum(
        -(-n // 4) for n in range(1, 9))


def _unit_scale():
    """area_scale.inc read as text: {unit: (arrays, rest)}, (1, 1) for a row of zeros."""
    import re

    text = (Path(__file__).resolve().parent.parent / "rtl_model" / "area_scale.inc").read_text()
    rows = re.findall(r"\{([0-9.]+), ([0-9.]+)\}, /\* (\w+)", text)
    return {u: (float(a), float(r)) if float(a) > 0 else (1.0, 1.0) for a, r, u in rows}


def test_area_of_a_hand_counted_design():
    # A flat grey stream at 64 x 64 (positions sQ8.4: doubled width wc = 14, columns 11 bits,
    # accumulators 31 bits, one colour channel, no depth unit), the default design, GE by area.h's
    # table (adder 12, incrementer 4.5, comparator 6.2, range check 2, register 8.67, mux 3 per
    # bit; multiplier 12.5 per bit product; shifter 3 per bit and stage; divider 12 b + 8.67 (a + b)):
    #   setup      vertex registers 3 x (2 wc + 14) x 8.67 = 1092.42; sort comparators 3 x 14 x 6.2
    #              = 260.4; edge deltas 6 x 15 x 12 = 1080; area multipliers 2 x 15 x 15 x 12.5 =
    #              5625; edge dividers 3 x (12 x 30 + 8.67 x (10 + 30)) = 2120.4      -> 10178.22
    #   edge_walk  columns 2 x 11 x 12 = 264; remainders 2 x 30 x 12 = 720; registers 2 x 41 x 8.67
    #              = 710.94; colour step adder 31 x 12 = 372; start and step registers 93 x 8.67
    #              = 806.31                                                          -> 2873.25
    #   span_dda   accumulator, step, count (8), width (9) and lane registers 80 x 8.67 = 693.6;
    #              adder 31 x 12 = 372; wrap and load muxes 3 x 31 x 3 = 279; pixels-left adders
    #              2 x 8 x 12 = 192; lane compares 4 x 8 x 6.2 = 198.4 -> 1735; the register-width
    #              mask, 31 bits over 31 positions, 31 x 5 x 3 = 465 (an array)
    #   output     v 255 subtractor 31 x 12 = 372; rounding increment of the 18 bits above the
    #              fraction's last 18 x 4.5 = 81; clamps 2 x 17 x 2 = 68; code 10 x 8.67 = 86.7 -> 607.7
    # and each unit with RTL times its calibration (area_scale.inc: arrays, rest).
    p = ScreenPrims(64, 64, np.array([0, 3]), np.zeros(1, np.uint8), np.array([1.0, 60.0, 1.0]),
                    np.array([1.0, 1.0, 60.0]), np.full(3, 0.5), np.full((3, 3), 0.5), np.full((1, 3), 0.5),
                    np.tile([0.0, 0.0, 1.0], (3, 1)))
    d = design_mod.resolve({"width": 64, "height": 64})
    ds = design_mod.to_struct(d)
    a = metrics.area_figures(ds, quantise(d, p, ds))
    sc = _unit_scale()
    assert sc["setup"] == sc["edge_walk"] == (1.0, 1.0)
    want = {"setup": 10178.22, "edge_walk": 2873.25,
            "span_dda": 1735.0 * sc["span_dda"][1] + 465.0 * sc["span_dda"][0],
            "output": 607.7 * sc["output"][1]}
    got = {k: v for k, v in a["area_by_unit"].items() if v}
    assert set(got) == set(want)
    for k in want:
        assert got[k] == pytest.approx(want[k], abs=0.15), k
    assert a["area_ge"] == pytest.approx(sum(want.values()), abs=0.3)


def phong_square(normals, light, material, design, with_stream=False):
    """Two Phong triangles filling a 16 x 16 frame, one directional light."""
    x = np.array([0.0, 16.0, 0.0, 16.0, 16.0, 0.0])
    y = np.array([0.0, 0.0, 16.0, 0.0, 16.0, 16.0])
    n = np.asarray(normals, float).reshape(6, 3)
    L = np.asarray(light, float).reshape(1, 3)
    H = L + np.array([0.0, 0.0, 1.0])
    H /= np.linalg.norm(H)
    amb, dif, spe, shin = material
    p = ScreenPrims(16, 16, np.array([0, 3, 6]), np.full(2, 2, np.uint8), x, y, np.full(6, 0.5),
                    np.zeros((6, 3)), np.zeros((2, 3)), n, prim_material=np.zeros(2, np.int32),
                    mat_ambient=np.full((1, 3), amb), mat_diffuse=np.full((1, 1, 3), dif),
                    mat_specular=np.full((1, 1, 3), spe), mat_shininess=np.array([float(shin)]),
                    light_dir=L, light_half=H, light_interp=np.zeros(1, bool), vlight=np.zeros((6, 1, 3)),
                    vhalf=np.zeros((6, 1, 3)))
    return run(p, design, with_stream)


@pytest.mark.parametrize("design", [{}, {"depth_test": "on"}, {"norm_method": "exact", "depth_test": "on"}])
def test_a_light_at_exactly_ninety_degrees_adds_nothing(design):
    # N = +z everywhere, L = +x: N.L = 0 exactly; H = (1, 0, 1) / sqrt 2 makes N.H = 0.707, so a
    # specular term let through the gate (N.L > 0) would add 0.9 x 0.707 x 255 = 162 LSB.
    # The shader's contract leaves the ambient alone: its code 819 / 4096 (0.2 at 12 bits)
    # times 255, rounded: 51. With a depth unit the reference shades a pixel at a time.
    d, r = phong_square(np.tile([0.0, 0.0, 1.0], (6, 1)), [1.0, 0.0, 0.0], (0.2, 0.6, 0.9, 1), design)
    drawn = r.ids >= 0
    assert drawn.all()
    assert np.all(r.rgb[drawn] == 51)
    assert np.all(np.rint(np.clip(r.ref[drawn], 0, 1) * 255) == 51)
    assert r.counters["sat"]["shader"] == 0


def test_the_terminator_line():
    # normals tilt from -x to +x across the frame, L = +x: N.L crosses 0 on the middle column.
    # Where the reference's N.L is clearly negative the model draws the ambient alone; nowhere
    # is a pixel above the design's bound without an event.
    from pyharness import bounds
    from pyharness.render import Frame

    t = 0.5
    n = np.array([[-t, 0, 1], [t, 0, 1], [-t, 0, 1], [t, 0, 1], [t, 0, 1], [-t, 0, 1]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    d, r, stream = phong_square(n, [1.0, 0.0, 0.0], (0.2, 0.6, 0.9, 1), {}, with_stream=True)
    aux = r.shade_aux[:, :, 1]
    dark = (r.ids >= 0) & (aux < -0.01)
    lit = (r.ids >= 0) & (aux > 0.01)
    assert dark.sum() > 50 and lit.sum() > 50
    assert np.all(r.rgb[dark] == 51)
    assert np.all(r.rgb[lit].astype(int) > 51 + 30)  # diffuse and specular where N.L > 0
    fb = bounds.frame_bounds(d, stream, r.ids, r.ref_ids, r.prim_events, r.shade_aux)
    f = Frame(None, d, stream, r.rgb, r.ids, r.ref, r.ref_ids, r.counters, {}, {}, None, r.prim_events,
              r.shade_aux, r.ref_depth)
    assert bounds.check(f, fb)["silent_error_pixels"] == 0


def test_a_normal_longer_than_one_is_clamped_by_the_shader():
    # norm_method none passes N = (0, 0, 1.25) through: N.L = 1.25 narrows to uQ1.pf and
    # saturates at 1 (counted on every pixel), so the colour is ambient + diffuse:
    # (819 + 2048) / 4096 x 255 = 178.49 -> 178, the reference's 0.7 x 255 rounded too
    d, r = phong_square(np.tile([0.0, 0.0, 1.25], (6, 1)), [0.0, 0.0, 1.0], (0.2, 0.5, 0.0, 1),
                        {"norm_method": "none"})
    drawn = r.ids >= 0
    assert np.all(r.rgb[drawn] == 178)
    assert r.counters["sat"]["shader"] == drawn.sum()
    # the exact normaliser brings it to unit length: the same codes, nothing clamped
    d, r2 = phong_square(np.tile([0.0, 0.0, 1.25], (6, 1)), [0.0, 0.0, 1.0], (0.2, 0.5, 0.0, 1),
                         {"norm_method": "exact"})
    assert np.array_equal(r2.rgb, r.rgb) and r2.counters["sat"]["shader"] == 0
