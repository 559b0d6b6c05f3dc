"""Perspective-correct interpolation (interp = "perspective", rtl_model/persp.h): the stream's 1/w,
the divider's methods against the perspective-correct reference and their bounds, affine's cost
on the scenes that show it, and the frame the same on any number of threads."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pyharness import bounds, design, native, render
from pyharness.geometry import guard_band, screen_primitives
from pyharness.scene import load_scene
from pyharness.stream import invw_normalised, quantise

ROOT = Path(__file__).resolve().parent.parent
PERSP = {"interp": "perspective"}
METHODS = {
    "exact": PERSP,
    "recip": dict(PERSP, persp_method="recip"),
    "subdivide": dict(PERSP, persp_method="subdivide"),
}


def _frame(scene: str, over: dict, W: int = 480, H: int = 270):
    return render.render(scene, dict(over, width=W, height=H))


def _check(f) -> dict:
    return bounds.check(f, render.frame_bounds(f))


def _errors(model_rgb, model_id, ref_rgb, ref_id, bits=8):
    m = (model_id >= 0) & (model_id == ref_id)
    code = np.rint(np.clip(ref_rgb, 0, 1) * (2 ** bits - 1))
    return np.abs(model_rgb.astype(np.float64) - code)[m]


@pytest.mark.parametrize("scene", ["rotated_quad", "sphere_grid"])
def test_orthographic_scenes_draw_the_same_either_way(scene):
    # every vertex has w = 1: a q of 1 divides exactly, so the exact divider changes no bit
    a, p = _frame(scene, {}), _frame(scene, PERSP)
    assert np.all(p.stream.arrays["invw"] == 1.0)
    assert np.all(p.stream.arrays["invw_q"] == 2 ** p.design["persp_frac_bits"])
    assert np.array_equal(a.model_rgb, p.model_rgb) and np.array_equal(a.model_id, p.model_id)
    # the reference's other path (a weighted sum over a sum of weights) rounds otherwise in the
    # last place
    assert np.array_equal(a.ref_id, p.ref_id) and np.allclose(a.ref_rgb, p.ref_rgb, rtol=0, atol=1e-12)
    assert p.counters["busy"]["persp"] > 0 and a.counters["busy"]["persp"] == 0
    assert p.counters["cycles_total"] > a.counters["cycles_total"]  # the divider's pipeline depth


def test_the_stream_carries_one_over_w_normalised_per_primitive():
    f = _frame("floor", PERSP)
    a = f.stream.arrays
    offs, pf = a["prim_offsets"], f.design["persp_frac_bits"]
    assert a["invw"].shape == a["x"].shape and np.all(a["invw"] > 0)
    top = np.maximum.reduceat(a["invw_q"], offs[:-1])
    assert np.all(top == 2 ** pf)  # each primitive's nearest vertex is 1 exactly
    q = invw_normalised(a["invw"], offs)
    assert np.all(np.abs(a["invw_q"] / 2.0 ** pf - q) <= 2.0 ** -(pf + 1))
    # the floor recedes: its primitives' vertices are far apart in w
    ratio = np.maximum.reduceat(a["invw"], offs[:-1]) / np.minimum.reduceat(a["invw"], offs[:-1])
    assert ratio.max() > 3


def test_the_reference_is_perspective_correct():
    """The reference's colour at a pixel centre against the definition, evaluated here from the
    float stream: screen-space barycentrics on the position codes, each weighted by its 1/w (and
    without the weights, the affine reference)."""
    f, g = _frame("floor", PERSP, 240, 135), _frame("floor", {}, 240, 135)
    a = f.stream.arrays
    sp = 2.0 ** f.design["subpixel_bits"]
    ys, xs = np.nonzero(f.ref_id >= 0)
    pick = np.linspace(0, ys.size - 1, 200).astype(int)
    far = 0
    for y, x in zip(ys[pick], xs[pick]):
        p = f.ref_id[y, x]
        v = slice(a["prim_offsets"][p], a["prim_offsets"][p + 1])
        X, Y = a["xq"][v] / sp, a["yq"][v] / sp
        cx, cy = x + 0.5, y + 0.5
        area = (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0])
        b1 = ((cx - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (cy - Y[0])) / area
        b2 = ((X[1] - X[0]) * (cy - Y[0]) - (cx - X[0]) * (Y[1] - Y[0])) / area
        b = np.array([1 - b1 - b2, b1, b2])
        w = b * a["invw"][v]
        want = (w[:, None] * a["color"][v]).sum(axis=0) / w.sum()
        assert np.allclose(f.ref_rgb[y, x], want, rtol=0, atol=1e-9), (x, y)
        affine = (b[:, None] * a["color"][v]).sum(axis=0)
        assert g.ref_id[y, x] == p and np.allclose(g.ref_rgb[y, x], affine, rtol=0, atol=1e-9), (x, y)
        far += np.abs(want - affine).max() > 0.05
    assert far > 20  # the two definitions differ on this scene


@pytest.mark.parametrize("scene", ["floor", "corridor"])
def test_exact_is_within_its_bound_and_affine_is_not_close(scene):
    p = _frame(scene, PERSP)
    c = _check(p)
    assert c["silent_error_pixels"] == 0, c["silent_errors"]
    assert c["bound"]["pixels_unbounded"] == 0
    e = _errors(p.model_rgb, p.model_id, p.ref_rgb, p.ref_id)
    assert e.max() <= 3
    # the affine design against the perspective-correct reference: what the scene shows
    a = _frame(scene, {})
    m = render.frame_metrics(a, flip=False, worst=False)
    av = m["affine_vs_perspective"]
    assert av["interp"] == "affine" and av["max_abs_lsb"] >= (30 if scene == "floor" else 60)
    assert av["max_abs_lsb"] > 10 * e.max()
    # the same figure from the perspective design's side: its affine twin on the same stream
    mp = render.frame_metrics(p, flip=False, worst=False)
    assert mp["affine_vs_perspective"]["interp"] == "perspective"
    assert mp["affine_vs_perspective"]["max_abs_lsb"] >= av["max_abs_lsb"] - 2


def test_the_bound_under_perspective_is_tight_enough_to_catch_an_error():
    f = _frame("floor", PERSP)
    fb = render.frame_bounds(f)
    ys, xs = np.nonzero(fb.measured)
    assert np.nanmax(fb.bound[ys, xs]) < 2.0  # the exact divider's bound: a little over 1 LSB
    bad = f.model_rgb.copy()
    k = ys.size // 2
    bad[ys[k], xs[k], 1] = (int(bad[ys[k], xs[k], 1]) + 3) % 256
    g = render.Frame(**{**f.__dict__, "model_rgb": bad})
    c = bounds.check(g, fb)
    assert c["silent_error_pixels"] == 1 and c["silent_errors"][0]["x"] == xs[k]


@pytest.mark.parametrize("scene", ["floor", "corridor", "teapot_phong", "point_light"])
@pytest.mark.parametrize("method", ["recip", "subdivide"])
def test_recip_and_subdivide_follow_their_bounds(scene, method):
    f = _frame(scene, METHODS[method], 320, 180)
    c = _check(f)
    assert c["silent_error_pixels"] == 0, c["silent_errors"]
    assert c["bound"]["pixels_unbounded"] == 0


def test_cheaper_dividers_cost_error_and_subdivide_costs_cycles():
    coarse = dict(PERSP, persp_method="recip", persp_recip_iterations=0, persp_recip_seed_bits=3)
    mean = lambda f: _errors(f.model_rgb, f.model_id, f.ref_rgb, f.ref_id).mean()  # noqa: E731
    # Gouraud colours carry the reciprocal's relative error (2^-4 here) into the codes
    g_exact, g_coarse = _frame("floor", PERSP, 320, 180), _frame("floor", coarse, 320, 180)
    assert _check(g_coarse)["silent_error_pixels"] == 0
    assert mean(g_coarse) > 10 * mean(g_exact)
    # a Phong vector's common scale is the normaliser's to remove: the same reciprocal on N, L and
    # H of a pixel leaves their directions alone
    exact_norm = {"norm_method": "exact"}
    p_exact = _frame("corridor", dict(PERSP, **exact_norm), 320, 180)
    p_coarse = _frame("corridor", dict(coarse, **exact_norm), 320, 180)
    c = _check(p_coarse)
    assert c["silent_error_pixels"] == 0
    # ... and the bound knows it: the common scale moves a vector's length, not its direction
    assert c["bound"]["max_lsb"] < 2 * _check(p_exact)["bound"]["max_lsb"]
    assert mean(p_coarse) < mean(p_exact) + 0.05
    f = {m: _frame("corridor", o, 320, 180) for m, o in METHODS.items()}
    # a division a span on short spans waits for the divider; exact and recip keep the lanes' rate
    cyc = {k: v.counters["cycles_total"] for k, v in f.items()}
    assert cyc["subdivide"] > 1.5 * cyc["exact"]
    assert abs(cyc["recip"] - cyc["exact"]) < 0.01 * cyc["exact"]
    busy = {k: v.counters["busy"]["persp"] for k, v in f.items()}
    assert busy["exact"] == busy["recip"] == f["exact"].counters["busy"]["span_dda"]


def test_a_perspective_frame_is_the_same_on_any_number_of_threads():
    from tests.test_threads import _same_on_threads

    for scene, over in (("corridor", {"depth_test": "on"}), ("floor", {"persp_method": "subdivide"}),
                        ("teapot_phong", {"persp_method": "recip"})):
        s = load_scene(scene)
        d = render.resolve_design(s, dict(PERSP, **over), 320, 200)
        stream = quantise(d, screen_primitives(s, 320, 200, guard_band(d), d["interp"]), design.to_struct(d))
        _same_on_threads(d, stream, 320, 200, threads=(2, 3))


def test_guard_band_pieces_take_their_attributes_perspective_correctly():
    from pyharness import geometry

    # one triangle far past the guard band: 1/w 1 at two vertices, 0.1 at the third
    part = {"sizes": np.array([3]), "corner_x": np.array([10.0, 300.0, 5000.0]),
            "corner_y": np.array([10.0, 200.0, 20.0]), "corner_z": np.array([0.1, 0.2, 0.9]),
            "corner_invw": np.array([1.0, 1.0, 0.1]), "corner_color": np.array([[0.0] * 3, [0.0] * 3, [1.0] * 3]),
            "corner_normal": np.zeros((3, 3)), "corner_vlight": np.zeros((3, 0, 3)),
            "corner_vhalf": np.zeros((3, 0, 3)), "flat_color": np.zeros((1, 3)), "depth": np.array([0.5]),
            "shading": np.array([1], np.uint8)}
    stats = {"culled_outside": 0}
    for interp in ("affine", "perspective"):
        out = geometry._clip_guard(dict(part), 1023.0, False, stats, interp)
        x, c, q = out["corner_x"], out["corner_color"][:, 0], out["corner_invw"]
        # along the edge from vertex 0 to vertex 2, the new vertex at x = 1022
        k = int(np.argmin(np.abs(x - 1022.0) + np.abs(out["corner_y"] - (10 + 10 * (1012 / 4990)))))
        t = (x[k] - 10.0) / 4990.0
        assert math.isclose(q[k], 1.0 + t * (0.1 - 1.0), rel_tol=1e-9)  # 1/w is affine on screen
        want = t if interp == "affine" else t * 0.1 / (1.0 + t * (0.1 - 1.0))
        assert math.isclose(c[k], want, rel_tol=1e-9), interp


def test_bad_perspective_inputs_are_refused_by_name(tmp_path):
    s = load_scene("floor")
    d = render.resolve_design(s, PERSP, 64, 36)
    ds = design.to_struct(d)
    stream = quantise(d, screen_primitives(s, 64, 36, guard_band(d), "perspective"), ds)
    bad = dict(stream.arrays)
    bad["invw_q"] = stream.arrays["invw_q"].copy()
    bad["invw_q"][5] = 0
    alt = type(stream)(stream.width, stream.height, bad, stream.formats)
    with pytest.raises(native.SpanfxError, match=r"invw_q\[5\] = 0"):
        render.run_model(ds, alt, 64, 36)
    prims = screen_primitives(s, 64, 36, guard_band(d), "perspective")
    prims.invw = prims.invw.copy()
    prims.invw[7] = float("nan")
    with pytest.raises(native.SpanfxError, match=r"invw"):
        quantise(d, prims, ds)
    # 1/w must fit the accumulators that carry it
    (tmp_path / "d.toml").write_text('interp = "perspective"\npersp_frac_bits = 24\ndda_frac_bits = 20\n')
    r = subprocess.run([sys.executable, "-m", "pyharness", "render", "floor", "--width", "64", "--height", "36",
                        "--design", str(tmp_path / "d.toml"), "--out", str(tmp_path / "o")], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 2 and "persp_frac_bits" in r.stderr and not (tmp_path / "o").exists()


def test_render_writes_the_affine_comparison(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pyharness", "render", "corridor", "--width", "160", "--height", "90",
                        "--out", str(tmp_path / "c")], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "c" / "metrics.json").read_text())
    assert m["affine_vs_perspective"]["max_abs_lsb"] > 20
    assert (tmp_path / "c" / "affine_error.png").is_file() and "Affine vs perspective" in r.stdout
    r = subprocess.run([sys.executable, "-m", "pyharness", "render", "rotated_quad", "--width", "96", "--height", "36",
                        "--out", str(tmp_path / "o")], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "affine_vs_perspective" not in json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert not (tmp_path / "o" / "affine.png").exists()


def test_the_divider_has_its_area_and_is_left_out_when_affine():
    m = {k: render.frame_metrics(_frame("corridor", o, 160, 90), flip=False, worst=False) for k, o in METHODS.items()}
    aff = render.frame_metrics(_frame("corridor", {}, 160, 90), flip=False, worst=False)
    assert aff["units_omitted"]["persp"] == "interp affine: attributes interpolated in screen space"
    assert aff["area_by_unit"]["persp"] == 0 and aff["cycles_by_unit"]["persp"] == 0
    a = {k: v["area_by_unit"]["persp"] for k, v in m.items()}
    # a pipelined divider per channel and lane, a reciprocal and a multiply, or two iterative dividers
    assert a["exact"] > a["recip"] > a["subdivide"] > 0
    for v in m.values():
        assert "persp" not in v["units_omitted"]
        for u in ("setup", "edge_walk", "span_dda"):  # the 1/w channel and the premultiply
            assert v["area_by_unit"][u] > aff["area_by_unit"][u], u
    flat = render.frame_metrics(_frame("sphere_flat", PERSP, 64, 64), flip=False, worst=False)
    assert flat["units_omitted"]["persp"] == "only flat primitives: no attribute to divide"


@pytest.fixture(scope="module")
def persptable_rows(tmp_path_factory):
    import csv

    from pyharness import persptable

    out = tmp_path_factory.mktemp("pt")
    persptable.write(out)
    with open(out / "persptable.csv") as fh:
        rows = list(csv.DictReader(fh))
    return out, rows


def _pt(rows, method, n, ratio, **kw):
    for r in rows:
        if (r["method"] == method and int(r["span_pixels"]) == n and float(r["depth_ratio"]) == ratio
                and all(int(r[k]) == v for k, v in kw.items())):
            return {k: (v if k == "method" else float(v)) for k, v in r.items()}
    raise KeyError((method, n, ratio, kw))


@pytest.mark.parametrize("ratio", [2.0, 4.0, 16.0, 100.0])
def test_persptable_against_closed_forms(persptable_rows, ratio):
    _, rows = persptable_rows
    # affine against a(t) = t / (r (1 - t) + t): the largest gap, (sqrt r - 1) / (sqrt r + 1),
    # lies at t = sqrt r / (sqrt r + 1); a 256-pixel span samples it to within its slope's step
    s = math.sqrt(ratio)
    peak = (s - 1) / (s + 1) * 255
    aff = _pt(rows, "affine", 256, ratio)
    assert peak - 0.5 <= aff["max_lsb"] <= peak + 1e-9
    # the exact divider is within half an accumulator LSB, recip within its relative error
    assert _pt(rows, "exact", 256, ratio)["max_lsb"] < 0.01
    rel = bounds.recip_rel({"recip_method": "nr", "recip_frac_bits": 20, "recip_seed_bits": 6, "recip_iterations": 1})
    assert _pt(rows, "recip", 64, ratio, persp_recip_seed_bits=6, persp_recip_iterations=1)["max_lsb"] <= 255 * rel
    # exact points at both ends only: a 64-pixel span subdivided every 64 pixels is affine
    assert _pt(rows, "subdivide", 64, ratio, persp_span=64)["max_lsb"] == pytest.approx(
        _pt(rows, "affine", 64, ratio)["max_lsb"], abs=0.02)
    # finer subdivision, smaller chords
    errs = [_pt(rows, "subdivide", 256, ratio, persp_span=n)["max_lsb"] for n in (64, 16, 4)]
    assert errs[0] > errs[1] > errs[2]


def test_persptable_costs(persptable_rows):
    out, rows = persptable_rows
    # a 64-pixel span subdivided every 16: points 0, 16, 32, 48, 63 and the last, short segment's
    # chord step, at di + f + 2 = 32 cycles each
    assert _pt(rows, "subdivide", 64, 2.0, persp_span=16)["cycles_span"] == 6 * 32
    assert _pt(rows, "exact", 64, 2.0)["cycles_span"] == 64 and _pt(rows, "exact", 64, 2.0)["latency"] == 32
    assert _pt(rows, "recip", 64, 2.0, persp_recip_seed_bits=6, persp_recip_iterations=2)["latency"] == 6
    assert _pt(rows, "affine", 64, 2.0)["area_ge"] == 0
    assert 0 < _pt(rows, "subdivide", 64, 2.0, persp_span=16)["area_ge"] < _pt(rows, "exact", 64, 2.0)["area_ge"]
    assert (out / "persptable.png").stat().st_size > 10_000
    assert "| subdivide 16 |" in (out / "persptable.md").read_text()


def test_a_sweep_and_fit_search_the_divider(tmp_path):
    import pandas as pd

    from pyharness import sweep

    (tmp_path / "s.toml").write_text("""
[space]
sampling = "grid"
scenes = ["floor"]
width = 96
height = 54
[base]
interp = "perspective"
[axes]
persp_method = ["exact", "recip", "subdivide"]
persp_recip_iterations = [0, 1]
""")
    space = sweep.load_space(tmp_path / "s.toml")
    sweep.run(space, tmp_path / "out", workers=1, progress=False)
    df = pd.read_csv(tmp_path / "out" / "results.csv")
    assert len(df) == 6 and (df.status == "ok").all() and (df.silent_error_pixels == 0).all()
    assert set(df["design.persp_method"]) == {"exact", "recip", "subdivide"}
    recip = df[df["design.persp_method"] == "recip"].set_index("design.persp_recip_iterations")
    assert recip.loc[0, "max_abs_lsb"] > recip.loc[1, "max_abs_lsb"]  # a Newton step on a coarse seed
    # fit: the smallest divider that holds the budget, its leaner neighbours breaking it
    (tmp_path / "f.toml").write_text("""
[space]
scenes = ["floor"]
width = 96
height = 54
[base]
interp = "perspective"
persp_method = "recip"
[axes]
persp_recip_seed_bits = [3, 4, 6, 8]
persp_recip_iterations = [0, 1, 2]
""")
    r = sweep.fit("floor", "max_abs_lsb<=1", "area", sweep.load_space(tmp_path / "f.toml"), 96, 54)
    assert r["metrics"]["max_abs_lsb"] <= 1 and r["design"]["persp_method"] == "recip"
    for k, n in r["one_step_leaner"].items():
        assert n["holds"] is False or n["value"] is None, (k, n)


def test_depth_is_not_divided():
    # window z is affine in screen space: the depth unit sees the same z codes either way, so the
    # same fragments win; only the colours between the vertices move
    a = _frame("teapot", {"depth_test": "on"}, 320, 180)
    p = _frame("teapot", dict(PERSP, depth_test="on"), 320, 180)
    assert p.stream.n_prims == a.stream.n_prims and np.array_equal(a.model_id, p.model_id)
    assert a.counters["depth_failed"] == p.counters["depth_failed"] and a.counters["sat"]["depth"] == \
        p.counters["sat"]["depth"]
    assert not np.array_equal(a.model_rgb, p.model_rgb)


def test_trace_shows_the_divider():
    from pyharness import trace

    t = trace.trace("floor", PERSP, 200, 100, 320, 180)
    names = [s["stage"] for s in t["stages"]]
    assert names[:2] == ["span_dda: colour q, and q", "persp: colour divided"] and t["parted_at"] is None
    assert all(s["diff_lsb"] <= 0.5 for s in t["stages"][:2])
    a = trace.trace("floor", {}, 200, 100, 320, 180)
    assert [s["stage"] for s in a["stages"]][0] == "span_dda: colour interpolated"


def test_the_widest_channel_set_fits(tmp_path):
    """Phong with four interpolated lights (27 channels), 1/w and z: the most channels a primitive
    has, through setup, the walker, the blocks and the divider, on one thread and on three."""
    from tests.test_threads import _same_on_threads

    text = (ROOT / "pyharness" / "scenes" / "corridor.toml").read_text()
    extra = "".join(f"""
[[lights]]
type = "point"
position = [{x}, -0.6, -{z}]
color = [0.5, 0.5, 0.5]
intensity = 0.4
""" for x, z in ((0.4, 4), (-0.4, 12)))
    scene = tmp_path / "corridor4.toml"
    scene.write_text(text.replace("[[materials]]", extra + "\n[[materials]]", 1))
    s = load_scene(str(scene))
    d = render.resolve_design(s, dict(PERSP, depth_test="on"), 160, 90)
    stream = quantise(d, screen_primitives(s, 160, 90, guard_band(d), "perspective"), design.to_struct(d))
    assert int(stream.arrays["light_interp"].sum()) == 4
    _same_on_threads(d, stream, 160, 90, threads=(3,))
    f = render.render(str(scene), dict(PERSP, depth_test="on", width=160, height=90))
    c = _check(f)
    assert c["silent_error_pixels"] == 0 and f.counters["busy"]["persp"] > 0


def test_an_affine_design_too_narrow_for_the_divider_still_gets_its_comparison():
    # dda_frac_bits 6 is below the least persp_frac_bits (8): no perspective design fits it, but
    # its affine frame is still measured against the perspective-correct reference
    f = _frame("floor", {"dda_frac_bits": 6, "color_frac_bits": 4}, 160, 90)
    m = render.frame_metrics(f, flip=False, worst=False)
    assert m["affine_vs_perspective"]["max_abs_lsb"] > 20
    with pytest.raises(Exception, match="persp_frac_bits"):
        design.to_struct(dict(f.design, interp="perspective"))
