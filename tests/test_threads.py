"""One frame on many threads (spanfx_render_threads, `spanfx render --threads`): the frame,
the primitive ids, every primitive's events and every counter are those of one thread."""

import numpy as np
import pytest

from pyharness import design, native, render
from pyharness.corpus import RngDraw, draw_design, draw_prims, draw_scene
from pyharness.geometry import guard_band, screen_primitives
from pyharness.scene import load_scene
from pyharness.stream import quantise


def _traced(ds, stream, W: int, H: int):
    """The frame of a traced render: the whole frame as one band, span by span."""
    L = native.lib()
    rgb, ids, raw, err = np.empty((H, W, 3), np.uint16), np.empty((H, W), np.int32), native.new_counters(), \
        native.errbuf()
    native.check(L.spanfx_render_traced(ds, stream.c_view(), native.ptr(rgb), native.ptr(ids), native.ptr(raw), err,
                                        len(err)), err, "traced")
    return rgb, ids, raw


def _same_on_threads(d: dict, stream, W: int, H: int, threads=(2, 3, 4, 7)) -> None:
    ds = design.to_struct(d)
    rgb, ids, raw, ev = render.run_model(ds, stream, W, H, events=True)
    # bands and blocks against one band span by span
    rgb_1, ids_1, raw_1 = _traced(ds, stream, W, H)
    assert np.array_equal(rgb, rgb_1) and np.array_equal(ids, ids_1), "bands draw another frame than one band"
    assert native.counters_to_dict(raw) == native.counters_to_dict(raw_1), "bands count otherwise than one band"
    # without per-primitive events a block gathers the runs of many primitives
    for t in (1,) + tuple(threads[:1]):
        rgb_n, ids_n, raw_n = render.run_model(ds, stream, W, H, threads=t)
        assert np.array_equal(rgb, rgb_n) and np.array_equal(ids, ids_n), \
            f"{t} thread(s) without events: another frame"
        assert native.counters_to_dict(raw) == native.counters_to_dict(raw_n), \
            f"{t} thread(s) without events: other counters"
    for t in threads:
        rgb_t, ids_t, raw_t, ev_t = render.run_model(ds, stream, W, H, events=True, threads=t)
        assert np.array_equal(rgb, rgb_t), f"{t} threads: another frame"
        assert np.array_equal(ids, ids_t), f"{t} threads: other primitive ids"
        assert np.array_equal(ev, ev_t), f"{t} threads: other events"
        one, many = native.counters_to_dict(raw), native.counters_to_dict(raw_t)
        assert one == many, f"{t} threads: counters differ: " + ", ".join(
            k for k in one if one[k] != many[k])


@pytest.mark.parametrize("scene_name,over", [
    ("teapot_phong", {"depth_test": "on"}),
    ("teapot", {}),
    ("suzanne", {"depth_test": "on"}),
    ("sphere_grid", {"norm_method": "lut", "power_method": "squaring"}),
    ("overlap", {"depth_test": "on", "depth_func": "greater"}),
    ("mach_bands", {"pixels_per_clock": 2}),
    ("point_light", {}),
])
def test_a_scene_draws_the_same_on_any_number_of_threads(scene_name, over):
    scene = load_scene(scene_name)
    W, H = 320, 200
    d = render.resolve_design(scene, over, W, H)
    stream = quantise(d, screen_primitives(scene, W, H, guard_band(d)), design.to_struct(d))
    _same_on_threads(d, stream, W, H)


@pytest.mark.parametrize("seed", range(40))
def test_random_frames_draw_the_same_on_any_number_of_threads(seed):
    """The corpus's designs and streams: slivers, polygons past the frame, saturating and
    wrapping designs, frames from 16 rows (one band) to 300, every shading."""
    draw = RngDraw(1000 + seed)
    # up to 5 bands of 64 rows; wider frames take bands of 32 rows and fewer, Phong frames past 2048
    # pixels 16 and fewer (band_rows in engine.c)
    W, H = draw.integer(16, 400) if seed % 5 else draw.integer(2000, 4500), draw.integer(16, 300)
    d = draw_design(draw, W, H)
    ds = design.to_struct(d)
    prims = draw_prims(draw, W, H, guard_band(d)) if seed % 2 else screen_primitives(
        draw_scene(draw, W, H), W, H, guard_band(d))
    if prims.prim_offsets.size <= 1:
        return
    try:
        stream = quantise(d, prims, ds)
        render.run_model(ds, stream, W, H)
    except native.SpanfxError as e:
        assert "depth_bits" in str(e)  # a depth unit narrower than the stream needs: refused alike
        return
    _same_on_threads(d, stream, W, H, threads=(2, 3))


def test_thread_counts_outside_the_range_are_refused():
    scene = load_scene("quad")
    d = render.resolve_design(scene, {}, 64, 48)
    ds = design.to_struct(d)
    stream = quantise(d, screen_primitives(scene, 64, 48, guard_band(d)), ds)
    for t in (0, -1, 65):
        with pytest.raises(native.SpanfxError, match="threads"):
            render.run_model(ds, stream, 64, 48, threads=t)


def test_the_render_command_on_threads_writes_the_same_frame(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent

    def run(*args):
        return subprocess.run([sys.executable, "-m", "pyharness", "render", "teapot_phong", "--width", "200",
                               "--height", "120", *args], cwd=root, capture_output=True, text=True)

    for t in ("1", "3"):
        r = run("--threads", t, "--out", str(tmp_path / t))
        assert r.returncode == 0, r.stderr
    a, b = (json.loads((tmp_path / t / "metrics.json").read_text()) for t in ("1", "3"))
    for k in ("max_abs_lsb", "error_histogram", "cycles_total", "cycles_by_unit", "saturation_events", "pixels_shaded"):
        assert a[k] == b[k], k
    assert (tmp_path / "1" / "fixed.png").read_bytes() == (tmp_path / "3" / "fixed.png").read_bytes()
    bad = run("--threads", "0", "--out", str(tmp_path / "bad"))
    assert bad.returncode == 2 and "--threads 0" in bad.stderr and not (tmp_path / "bad").exists()


def test_depth_saturation_counts_alike_in_bands_and_in_one():
    """Two overlapping triangles whose z reaches 0 and 1: the depth unit's narrowing clamps at
    both ends, and the one-pass spans count it as the span-by-span path does."""
    from pyharness.geometry import ScreenPrims

    W, H = 300, 260
    # vertices on pixel centres, where the interpolated z is the vertex's own to within rounding
    x = np.array([10.5, 290.5, 150.5, 10.5, 290.5, 150.5])
    y = np.array([10.5, 20.5, 250.5, 240.5, 245.5, 5.5])
    z = np.array([0.0, 1.0, 0.5, 1.0, 0.0, 0.999999])
    col = np.array([[0.1, 0.5, 0.9], [0.9, 0.2, 0.1], [0.4, 0.4, 0.4]] * 2)
    prims = ScreenPrims(W, H, np.array([0, 3, 6], np.int64), np.array([1, 1], np.uint8), x, y, z, col,
                        np.full((2, 3), 0.5), np.tile([0.0, 0.0, 1.0], (6, 1)))
    sat = []
    for bits, frac, rnd in ((8, 10, "trunc"), (8, 12, "half_up"), (10, 10, "trunc")):
        d = design.resolve({"width": W, "height": H, "depth_test": "on", "depth_bits": bits, "dda_frac_bits": frac,
                            "color_frac_bits": 8, "grad_round": rnd})
        ds = design.to_struct(d)
        stream = quantise(d, prims, ds)
        _, _, raw = render.run_model(ds, stream, W, H)
        sat.append(native.counters_to_dict(raw)["sat"]["depth"])
        _same_on_threads(d, stream, W, H, threads=(2, 3))
    assert min(sat) > 0, sat
