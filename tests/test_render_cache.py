"""What a sweep row reuses (render.FrameCache) and what it leaves out (render.row_metrics):
the same figures as a frame computed from nothing."""

import numpy as np
import pytest

from pyharness import bounds, design, native, render
from pyharness.corpus import RngDraw, draw_design
from pyharness.geometry import guard_band, screen_primitives
from pyharness.scene import load_scene
from pyharness.stream import quantise

W, H = 96, 64


def _alternates(f: design.Field, v):
    """Other values of a field to try, nearest first."""
    if f.kind == "bool":
        return [not v]
    if f.kind == "enum":
        return [c for c in f.choices if c != v]
    if f.kind == "real":
        return [v * 1.25, v * 0.8]
    if v == "auto":
        return [int(f.min) + 8, int(f.max)]
    return [x for x in (v + 1, v - 1, int(f.max), int(f.min)) if f.min <= x <= f.max] + (["auto"] if f.kind == "auto"
                                                                                       else [])


def _reference(d: dict, scene):
    ds = design.to_struct(d)
    stream = quantise(d, screen_primitives(scene, W, H, guard_band(d)), ds)
    return stream, render._reference(ds, stream, W, H)


@pytest.mark.parametrize("scene_name", ["teapot_phong", "sphere_grid"])
def test_a_design_the_digest_cannot_tell_apart_has_the_same_reference(scene_name):
    """Every design field the digest leaves out, changed alone: where the digest stays, so does
    the reference (image, ids, shading inputs and visibility)."""
    scene = load_scene(scene_name)
    base = render.resolve_design(scene, {"depth_test": "on"}, W, H)
    stream0, ref0 = _reference(base, scene)
    key0 = render.reference_digest(design.to_struct(base), stream0)
    same = 0
    for name, f in design.fields().items():
        if name in ("width", "height"):
            continue
        for alt in _alternates(f, base[name]):
            try:
                d = design.resolve(base, {name: alt})
                stream, ref = _reference(d, scene)
            except (design.DesignError, native.SpanfxError):
                continue
            if render.reference_digest(design.to_struct(d), stream) == key0:
                same += 1
                for a, b in zip(ref0, ref):
                    assert np.array_equal(a, b, equal_nan=True), f"{name} = {alt!r} changes the reference"
            break
    assert same >= 30  # most fields are the engine's own, which the reference never sees


def test_the_stream_codes_the_digest_leaves_out_do_not_reach_the_reference():
    scene = load_scene("teapot_phong")
    d = render.resolve_design(scene, {}, W, H)
    ds = design.to_struct(d)
    stream, ref0 = _reference(d, scene)
    listed = set(render.REFERENCE_CODE_ARRAYS + render.REFERENCE_FLOAT_ARRAYS)
    others = [k for k in stream.arrays if k not in listed]
    assert {"color_q", "normal_q", "zq", "mat_diffuse_q", "light_q"} <= set(others)
    for k in others:
        a = stream.arrays[k]
        stream.arrays[k] = np.ascontiguousarray(a // 2 + 1).astype(a.dtype)
        ref = render._reference(ds, stream, W, H)
        stream.arrays[k] = a
        for x, y in zip(ref0, ref):
            assert np.array_equal(x, y, equal_nan=True), f"the reference reads {k}"


def test_a_cached_frame_is_the_frame_computed_from_nothing():
    cache = render.FrameCache()
    over = [{"dda_frac_bits": 18}, {"dda_frac_bits": 22, "norm_method": "lut"}, {"subpixel_bits": 2}]
    for o in over:
        f = render.render("teapot_phong", o, W, H, cache=cache, gouraud=False)
        g = render.render("teapot_phong", o, W, H)
        for k in ("model_rgb", "model_id", "ref_rgb", "ref_id", "shade_aux", "prim_events"):
            assert np.array_equal(getattr(f, k), getattr(g, k)), k
        assert f.counters == g.counters and f.ref_depth == g.ref_depth
    # the first two share positions, so the second took the first's reference
    assert len(cache._refs) == 2
    f = render.render("teapot_phong", over[0], W, H, cache=cache)
    assert not f.ref_rgb.flags.writeable and not f.stream.arrays["x"].flags.writeable


@pytest.mark.parametrize("seed", range(6))
def test_the_row_figures_are_the_frame_figures(seed):
    """row_metrics evaluates the bound only where an error could exceed it: the silent-error
    figures are check()'s all the same, here on random designs, coarse ones among them."""
    d = draw_design(RngDraw(seed), W, H)
    scene = ["teapot_phong", "highlight", "teapot", "sphere_grid"][seed % 4]
    f = render.render(scene, {k: v for k, v in d.items() if k not in ("width", "height")}, W, H, gouraud=False)
    row = render.row_metrics(f)
    full = render.frame_metrics(f, flip=False, worst=False)
    for k in ("max_abs_lsb", "rms_lsb", "error_histogram", "silent_error_pixels", "silent_errors", "cycles_total",
              "area_ge"):
        assert row[k] == full[k], k


@pytest.mark.parametrize("scene_name,wrong", [("teapot_phong", None), ("teapot", 2)])
def test_a_silent_error_is_found_where_only_the_candidates_are_bounded(scene_name, wrong):
    """A pixel made wrong: by half the range on a Phong pixel, and by 2 LSB on a Gouraud pixel
    (whose bound is about 1 LSB: an error just past the least bound a pixel can have)."""
    f = render.render(scene_name, {}, W, H, gouraud=False)
    ys, xs = np.nonzero(f.model_id >= 0)
    y, x = ys[len(ys) // 2], xs[len(xs) // 2]
    f.model_rgb = f.model_rgb.copy()
    v = int(f.model_rgb[y, x, 1])
    f.model_rgb[y, x, 1] = 255 - v if wrong is None else (v + wrong if v + wrong <= 255 else v - wrong)
    full = bounds.check(f, render.frame_bounds(f))
    assert full["silent_error_pixels"] == 1
    row = render.row_metrics(f)
    assert row["silent_error_pixels"] == 1
    assert (row["silent_errors"][0]["x"], row["silent_errors"][0]["y"]) == (x, y)
    assert row["silent_errors"] == full["silent_errors"]


def _same_stream(a, b) -> None:
    assert (a.input_saturations, a.polygons_split, a.formats) == (b.input_saturations, b.polygons_split, b.formats)
    assert set(a.arrays) == set(b.arrays)
    for k, v in a.arrays.items():
        assert v.dtype == b.arrays[k].dtype and np.array_equal(v, b.arrays[k], equal_nan=True), k


@pytest.mark.parametrize("scene_name", ["teapot_phong", "sphere_grid", "corridor"])
def test_a_stream_from_the_memo_is_the_stream_quantised_afresh(scene_name):
    """quantise's memo keeps each array's codes by the format spanfx_quantize names: over random
    designs (every field drawn), the stream it gives is the one quantised from nothing, and two
    streams of one source have the same arrays wherever the reference reads them."""
    cache = render.FrameCache()
    scene = cache.scene(scene_name)
    digests, hits, earlier = {}, 0, []  # earlier: the code arrays of the streams before (kept alive)
    for seed in range(24):
        d = draw_design(RngDraw(100 + seed), W, H)
        ds = design.to_struct(d)
        prims = cache.prims(scene, W, H, guard_band(d), d["interp"])
        try:
            fresh = quantise(d, prims, ds)
        except native.SpanfxError as e:
            with pytest.raises(native.SpanfxError, match=str(e)[:40]):
                quantise(d, prims, ds, cache.codes)
            continue
        kept = quantise(d, prims, ds, cache.codes)
        codes = [v for k, v in kept.arrays.items() if k.endswith("q")]  # xq .. zq and the *_q
        seen = {id(v) for v in earlier}
        hits += sum(id(v) in seen for v in codes) > 2  # more than the positions shared
        earlier += codes
        _same_stream(fresh, kept)
        assert fresh.source is None and kept.source is not None
        assert all(not v.flags.writeable for v in kept.arrays.values())
        digests.setdefault(kept.source, set()).add(render.arrays_digest(kept))
    assert all(len(v) == 1 for v in digests.values())
    assert hits >= 12  # most designs share most formats with an earlier one


def test_the_memo_keeps_a_triangulation_per_position_format():
    """A polygon convex on codes of one precision and not of another: each precision's stream
    from the memo is its own."""
    from pyharness.geometry import ScreenPrims

    # the second vertex just inside the chord of its neighbours: a reflex corner at 2 bits
    xs = np.array([10.0, 21.3725, 30.0, 20.0])
    ys = np.array([10.2026, 12.1629, 13.66, 40.0])
    sp = ScreenPrims(W, H, np.array([0, 4]), np.array([1], np.uint8), xs, ys, np.full(4, 0.5),
                     np.full((4, 3), 0.5), np.full((1, 3), 0.5), np.tile([0.0, 0.0, 1.0], (4, 1)))
    memo, split = {}, set()
    for bits in (4, 8, 4, 2, 8):
        d = design.resolve({"width": W, "height": H, "subpixel_bits": bits})
        ds = design.to_struct(d)
        kept, fresh = quantise(d, sp, ds, memo), quantise(d, sp, ds)
        _same_stream(fresh, kept)
        split.add(kept.polygons_split)
    assert split == {0, 1}
