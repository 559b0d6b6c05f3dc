"""End to end: scene -> stream -> model and reference -> metrics and files."""

import json
import math

import numpy as np
import pytest

from pyharness import images, metrics, native
from pyharness.render import render, write_outputs
from pyharness.stream import quantise
from pyharness import design as design_mod
from pyharness.geometry import ScreenPrims

REQUIRED_KEYS = [
    "max_abs_lsb", "mean_abs_lsb", "rms_lsb", "psnr_db", "exact_fraction", "within_1lsb_fraction",
    "error_histogram", "coverage_mismatch_pixels", "pixels_shaded", "cycles_total", "cycles_by_unit",
    "clock_mhz", "frame_time_ms", "saturation_events", "sim_seconds", "design", "scene",
]


def test_teapot_default_within_one_lsb(teapot_frame):
    m = metrics.shading_error(teapot_frame.model_rgb, teapot_frame.model_id, teapot_frame.ref_rgb,
                              teapot_frame.ref_id, 8)
    assert m["coverage_mismatch_pixels"] == 0
    assert m["primitive_mismatch_pixels"] == 0
    assert m["pixels_covered"] > 250_000
    assert m["max_abs_lsb"] <= 1
    assert m["exact_fraction"] > 0.98
    assert sum(m["error_histogram"]) == m["channels_measured"]


def test_pixels_shaded_counts_every_write(teapot_frame):
    c = teapot_frame.counters
    covered = int((teapot_frame.model_id >= 0).sum())
    assert c["pixels_shaded"] >= covered  # overdraw counts each write
    # one fragment per clock by default; the teapot overlaps itself, so the depth unit rejects some
    assert c["busy"]["span_dda"] == c["pixels_shaded"] + c["depth_failed"] and c["depth_failed"] > 0
    assert c["cycles_total"] > c["busy"]["span_dda"]


def test_cycles_follow_pixels_per_clock():
    one = render("quad", {"pixels_per_clock": 1})
    four = render("quad", {"pixels_per_clock": 4})
    assert np.array_equal(one.model_rgb, four.model_rgb)
    assert four.counters["busy"]["span_dda"] < one.counters["busy"]["span_dda"] / 3
    assert four.counters["cycles_total"] < one.counters["cycles_total"]


def error_of(overrides, scene="teapot", **kw):
    f = render(scene, overrides, **kw)
    return metrics.shading_error(f.model_rgb, f.model_id, f.ref_rgb, f.ref_id, f.design["out_bits"])


def test_design_fields_change_the_model():
    base = error_of({})
    trunc = error_of({"out_round": "trunc"})
    assert trunc["mean_signed_lsb"] < -0.3 < base["mean_signed_lsb"]
    no_prestep = error_of({"prestep": False})
    assert no_prestep["rms_lsb"] > base["rms_lsb"]
    narrow = error_of({"dda_frac_bits": 12, "color_frac_bits": 12})
    assert narrow["rms_lsb"] > base["rms_lsb"]
    coarse_recip = error_of({"recip_method": "nr", "recip_iterations": 0, "recip_seed_bits": 3})
    assert coarse_recip["rms_lsb"] > base["rms_lsb"]
    good_recip = error_of({"recip_method": "nr", "recip_iterations": 2, "recip_seed_bits": 6})
    assert good_recip["max_abs_lsb"] <= 1


def test_flat_shading_matches_reference():
    m = error_of({"color_frac_bits": 16}, scene="teapot_flat")
    assert m["coverage_mismatch_pixels"] == 0
    # the only error left is the 2^-17 boundary rounding of the colour, which moves a code
    # across a rounding boundary for about 0.1 % of channels
    assert m["max_abs_lsb"] <= 1 and m["exact_fraction"] > 0.995


def test_dyadic_flat_and_gouraud_are_bit_exact():
    """Colours exactly representable at the boundary and a design whose every step is exact
    for them: the model must equal the correctly rounded reference on every channel."""
    from pyharness import native as nat
    d = design_mod.resolve({"width": 64, "height": 64, "coord_int_bits": 8, "out_round": "half_up"})
    ds = design_mod.to_struct(d)
    rng = np.random.default_rng(7)
    n = 40
    x = rng.integers(0, 64 * 16, 3 * n) / 16.0
    y = rng.integers(0, 64 * 16, 3 * n) / 16.0
    flat = rng.integers(0, 4096, (n, 3)) / 4096.0
    prims = _prims(x, y, np.repeat(flat, 3, axis=0))
    prims.prim_shading[:] = 0
    prims.flat_color[:] = flat
    s = quantise(d, prims, ds)
    rgb, ids = np.empty((64, 64, 3), np.uint16), np.empty((64, 64), np.int32)
    ref, rids = np.empty((64, 64, 3)), np.empty((64, 64), np.int32)
    err, raw = nat.errbuf(), nat.new_counters()
    L = nat.lib()
    v = s.c_view()
    nat.check(L.spanfx_render(ds, v, nat.ptr(rgb), nat.ptr(ids), nat.ptr(raw), err, len(err)), err, "model")
    fv = s.c_float_view()
    nat.check(L.spanfx_reference(ds, v, fv, nat.ptr(ref), nat.ptr(rids), err, len(err)), err, "reference")
    m = metrics.shading_error(rgb, ids, ref, rids, 8)
    assert m["pixels_covered"] > 1000 and m["coverage_mismatch_pixels"] == 0
    assert m["max_abs_lsb"] == 0 and m["exact_fraction"] == 1.0


def test_flat_cycles_skip_the_reciprocal():
    f = render("teapot_flat", {"depth_test": "off"})
    assert f.counters["busy"]["recip"] == 0
    # with the depth unit (the teapot overlaps itself) z is interpolated, through the reciprocal
    z = render("teapot_flat")
    assert z.counters["busy"]["recip"] > 0 and z.counters["busy"]["depth"] > 0
    g = render("teapot")
    assert g.counters["busy"]["recip"] > 0


def test_output_bits_16():
    m = error_of({"out_bits": 16, "dda_frac_bits": 28, "color_frac_bits": 16}, scene="quad")
    assert m["max_abs_lsb"] <= 40  # 16-bit codes resolve the 2^-17 boundary quantisation
    assert len(m["error_histogram"]) == m["max_abs_lsb"] + 1


def test_write_outputs(tmp_path, quad_frame):
    m = write_outputs(quad_frame, tmp_path)
    for name in ("fixed.png", "reference.exr", "error.png", "metrics.json", "stream.npz"):
        assert (tmp_path / name).is_file(), name
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".") and p.name != ".spanfx-output.json"], \
        "temporary files left"
    assert not [p for p in tmp_path.parent.iterdir() if ".spanfx-new-" in p.name or ".spanfx-old-" in p.name]
    saved = json.loads((tmp_path / "metrics.json").read_text())
    for k in REQUIRED_KEYS:
        assert k in saved, k
    assert saved["design"] == quad_frame.design
    assert set(saved["cycles_by_unit"]) == set(metrics.CHIP_UNITS)
    assert saved == json.loads(json.dumps(m))
    png = images.read_image(tmp_path / "fixed.png")
    assert np.array_equal(np.rint(png * 255).astype(np.uint16), quad_frame.model_rgb)
    exr = images.read_image(tmp_path / "reference.exr")
    assert np.allclose(exr, quad_frame.ref_rgb, rtol=1e-6, atol=1e-7)
    err = images.read_image(tmp_path / "error.png")
    assert err.shape == quad_frame.model_rgb.shape
    z = np.load(tmp_path / "stream.npz")
    for k in ("prim_offsets", "prim_shading", "x", "y", "color", "flat_color", "xq", "yq", "color_q", "flat_q"):
        assert k in z.files, k
    assert np.array_equal(z["xq"], quad_frame.stream.xq)
    # "auto" position bits: the least with width and height <= 2^(bits - 1), at least 8
    W, H = quad_frame.design["width"], quad_frame.design["height"]
    bits = max(8, math.ceil(math.log2(max(W, H))) + 1)
    assert quad_frame.design["coord_int_bits"] == "auto" and str(z["meta_position_format"]) == f"sQ{bits}.4"


def test_ten_bit_output_tiff(tmp_path):
    f = render("quad", {"out_bits": 10})
    write_outputs(f, tmp_path)
    tif = images.read_image(tmp_path / "fixed.tif")
    assert np.array_equal(np.rint(tif * 1023).astype(np.uint16), f.model_rgb)
    png = images.read_image(tmp_path / "fixed.png")
    assert np.array_equal(np.rint(png * 65535).astype(np.uint32) >> 6, f.model_rgb)


def test_error_map_colours():
    e = np.array([[0, 1, 2, 4], [8, 16, 99, -1], [-2, 3, 5, 9]])
    rgb = images.error_map_rgb(e)
    assert tuple(rgb[0, 0]) == (0, 0, 0)
    assert tuple(rgb[1, 2]) == (255, 255, 255)
    assert tuple(rgb[1, 3]) == images.COVERAGE_MISMATCH_COLOR
    assert tuple(rgb[2, 0]) == images.BACKGROUND_COLOR
    assert tuple(rgb[0, 3]) == tuple(rgb[2, 1])  # 3 and 4 share a bucket


def _prims(x, y, color):
    n = len(x) // 3
    return ScreenPrims(64, 64, np.arange(0, len(x) + 1, 3, dtype=np.int64), np.ones(n, np.uint8),
                       np.array(x, float), np.array(y, float), np.zeros(len(x)), np.array(color, float).reshape(-1, 3),
                       np.full((n, 3), 0.5), np.zeros((len(x), 3)))


def test_boundary_rejects_nan_and_out_of_range():
    d = design_mod.resolve({"width": 64, "height": 64, "coord_int_bits": 8})
    ds = design_mod.to_struct(d)
    good = [[0.1, 0.2, 0.3]] * 3
    with pytest.raises(native.SpanfxError, match=r"color\[1\]\[2\].*finite"):
        quantise(d, _prims([1, 20, 5], [1, 2, 30], [[0, 0, 0], [0, 0, float("nan")], [0, 0, 0]]), ds)
    with pytest.raises(native.SpanfxError, match=r"x\[2\] = 300 is outside sQ8.4"):
        quantise(d, _prims([1, 20, 300], [1, 2, 30], good), ds)
    with pytest.raises(native.SpanfxError, match=r"y\[0\] .*not a number"):
        quantise(d, _prims([1, 20, 30], [float("inf"), 2, 30], good), ds)


def test_boundary_saturates_bright_colours():
    d = design_mod.resolve({"width": 64, "height": 64, "coord_int_bits": 8})
    s = quantise(d, _prims([1, 20, 5], [1, 2, 30], [[3.0, 0.5, -0.2], [0.1, 0.1, 0.1], [0.2, 0.2, 0.2]]),
                 design_mod.to_struct(d))
    assert s.input_saturations == 2
    assert s.color_q[0, 0] == (1 << 13) - 1 and s.color_q[0, 2] == 0
    assert s.color_q[0, 1] == 2048  # 0.5 in uQ1.12


def test_stream_positions_round_half_even():
    d = design_mod.resolve({"width": 64, "height": 64, "coord_int_bits": 8, "subpixel_bits": 1})
    s = quantise(d, _prims([0.25, 0.75, 1.25], [-0.25, 3.0, 5.5], [[0.1] * 3] * 3), design_mod.to_struct(d))
    assert s.xq.tolist() == [0, 2, 2] and s.yq.tolist() == [0, 6, 11]
