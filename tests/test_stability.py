"""The stability catalogue, overflow accounting, and bit-exactness across compilers and threads."""

import json
import os
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from pyharness import design as design_mod
from pyharness import native, stability
from pyharness.render import model_and_reference, render
from pyharness.stream import quantise

ROOT = Path(__file__).resolve().parent.parent
REQUIRED = {"case", "design", "verdict", "max_abs_lsb", "rms_lsb", "bound_lsb", "demand_lsb", "events", "expected",
            "note", "silent_pixels", "explained_pixels", "unbounded_pixels", "pixels"}


@pytest.fixture(scope="module")
def default_rows(tmp_path_factory):
    return stability.run([("default", {})], tmp_path_factory.mktemp("st"))


def test_catalogue_covers_the_issue(default_rows):
    names = {r["case"] for r in default_rows}
    for want in ("opposite_normals", "near_opposite_179", "sliver_1e4", "zero_area_collinear", "subpixel",
                 "full_screen_8192", "at_coordinate_limits", "beyond_coordinate_limits", "exponent_1",
                 "exponent_2048", "grazing_light", "light_sum_above_1", "bad_normals_in_mesh", "closed_tiling"):
        assert want in names


def test_default_design_never_fails(default_rows):
    bad = [(r["case"], r["note"]) for r in default_rows if r["verdict"] == "fails"]
    assert not bad
    for r in default_rows:
        if r["case"] in ("bad_normals_in_mesh", "beyond_coordinate_limits"):
            continue
        assert REQUIRED <= set(r), r["case"]


def test_expected_flags(default_rows):
    by = {r["case"]: r for r in default_rows}
    # the degenerate normals are counted, and they lie where the design's bound has no finite value
    op = by["opposite_normals"]
    assert op["verdict"] == "within bound" and op["events"]["norm_degenerate"] > 0
    assert op["unbounded_pixels"] >= op["events"]["norm_degenerate"]
    # every case that draws measures pixels, under a bound that applies
    for r in default_rows:
        if r["case"] not in ("zero_area_collinear", "beyond_coordinate_limits", "bad_normals_in_mesh"):
            assert r["pixels"] > 0 and r["bound_lsb"] is not None and r["max_abs_lsb"] <= max(r["bound_lsb"], 255), r["case"]
    assert by["zero_area_collinear"]["events"]["prims_degenerate"] == 3
    assert by["closed_tiling"]["holes"] == 0 and by["closed_tiling"]["double_hits"] == 0
    assert by["closed_tiling"]["pixels"] > 4000
    assert "refused" in by["beyond_coordinate_limits"]["note"] and "outside sQ8.4" in by["beyond_coordinate_limits"]["note"]  # 64x64: auto position bits 8
    assert "bad_normals.obj:5" in by["bad_normals_in_mesh"]["note"]
    assert by["light_sum_above_1"]["events"]["sat.output"] > 0


def test_drift_of_a_short_dda_is_bounded_and_shown(tmp_path):
    # 14 fraction bits drift across an 8192-pixel span: the design's own bound says so, and the
    # row shows it is above what the case demands
    rows = stability.run([("short_dda", {"dda_frac_bits": 14})], tmp_path)
    r = next(r for r in rows if r["case"] == "full_screen_8192")
    assert r["verdict"] == "within bound" and r["max_abs_lsb"] > 1 and r["bound_lsb"] >= r["max_abs_lsb"]
    assert "above the case's demand of 1" in r["note"]


def test_events_explain_only_their_primitives_pixels(tmp_path):
    # 2 integer bits saturate the sub-pixel triangles' gradients: their pixels are explained,
    # the rest stay within the bound
    rows = stability.run([("narrow_int", {"dda_int_bits": 2, "dda_frac_bits": 14})], tmp_path)
    r = next(r for r in rows if r["case"] == "subpixel")
    assert r["verdict"] == "flagged" and r["explained_pixels"] > 0 and r["silent_pixels"] == 0


def test_an_error_no_event_explains_fails(tmp_path, monkeypatch):
    # the same run with 4 LSB added to every pixel of a primitive without events: silent
    real = stability.run_both

    def broken(*a, **kw):
        r = real(*a, **kw)
        clean = np.nonzero(r.prim_events == 0)[0]
        if clean.size:
            sel = r.ids == clean[0]
            r.rgb[sel] = np.minimum(r.rgb[sel].astype(np.int64) + 4, 255).astype(np.uint16)
        return r

    monkeypatch.setattr(stability, "run_both", broken)
    rows = stability.run([("default", {})], tmp_path)
    r = next(r for r in rows if r["case"] == "closed_tiling")
    assert r["verdict"] == "fails" and "silent" in r["note"] and r["silent_pixels"] > 0


def test_a_broken_case_does_not_stop_the_catalogue(tmp_path, monkeypatch):
    def boom(d):
        raise ZeroDivisionError("deliberately broken builder")

    case = stability.CASES[0]
    monkeypatch.setattr(case, "build", boom)
    rows = stability.run([("default", {})], tmp_path)
    assert rows[0]["verdict"] == "fails" and "deliberately broken" in rows[0]["note"]
    assert len(rows) == len(stability.CASES) and rows[-1]["verdict"] != "fails"


def test_cli_writes_both_files(tmp_path):
    d = tmp_path / "narrow.toml"
    d.write_text("dda_frac_bits = 14\n")
    r = subprocess.run([sys.executable, "-m", "pyharness", "stability", "--design", str(d), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    rows = json.loads((tmp_path / "o" / "stability.json").read_text())
    assert {r["design"] for r in rows} == {"default", "narrow"}
    md = (tmp_path / "o" / "stability.md").read_text()
    assert "| full_screen_8192 | narrow | within bound |" in md and "above the case's demand" in md
    assert "## Expected behaviour" in md


def run_prims(overrides, p):
    d = design_mod.resolve(overrides, {"width": p.width, "height": p.height})
    ds = design_mod.to_struct(d)
    s = quantise(d, p, ds)
    return s, model_and_reference(ds, s, p.width, p.height)


def test_overflow_is_counted_with_the_documented_output():
    """Each register overflowed on purpose: the event is counted and the output is the one the
    unit's header documents."""
    # boundary: a colour above the format saturates to the largest code
    p = stability.prims(32, 32, [[[1, 1], [31, 1], [1, 31]]], 1, color=[[2.5, 0.2, -0.1], [0.5] * 3, [0.5] * 3])
    s, (rgb, ids, *_, c, _, _) = run_prims({}, p)
    assert c["sat"]["input"] == 2 and s.color_q[0, 0] == (1 << 13) - 1 and s.color_q[0, 2] == 0
    # setup: colour 0 to 1.9 across a quarter pixel needs 7.6 per pixel, beyond sQ1.f: the gradient
    # saturates to the register's largest value and the event is counted
    p = stability.prims(32, 8, [[[1, 1], [1.25, 1], [1, 7]]], 1, color=[[0, 0, 0], [1.9, 1.8, 1.7], [0, 0, 0]])
    s, (rgb, ids, *_, c, _, _) = run_prims({"dda_int_bits": 1}, p)
    assert c["sat"]["setup"] >= 3
    # output: values above 1 clamp to the largest code
    p = stability.prims(32, 32, [[[1, 1], [31, 1], [1, 31]]], 1, color=[[1.5, 1.5, 1.5]] * 3)
    s, (rgb, ids, *_, c, _, _) = run_prims({}, p)
    # a grey triangle: the chip has one colour channel, so one clamp per pixel
    assert c["sat"]["output"] == int((ids >= 0).sum()) and rgb[ids >= 0].min() == 255
    s, (rgb3, ids3, *_, c3, _, _) = run_prims({"force_rgb": True}, p)
    assert c3["sat"]["output"] == 3 * int((ids >= 0).sum()) and np.array_equal(rgb3, rgb)
    # shader: without a normaliser a normal of length 1.2 gives N.L = 1.2, clamped to 1 and counted;
    # the exact normaliser brings it back to 1 and nothing is clamped
    tri = [[[1, 1], [31, 1], [1, 31]]]
    long_n = [[0, 0, 1.2]] * 3
    s, (rgb, ids, *_, c, _, _) = run_prims({"norm_method": "none"}, stability.prims(32, 32, tri, 2, normal=long_n))
    assert c["sat"]["shader"] >= int((ids >= 0).sum())
    s, (rgb2, ids, *_, c, _, _) = run_prims({"norm_method": "exact"}, stability.prims(32, 32, tri, 2, normal=long_n))
    assert c["sat"]["shader"] == 0
    assert np.array_equal(rgb, rgb2)  # the clamp gives exactly the unit-length result here


def test_threads_give_the_same_frames():
    designs = [{}, {"norm_method": "lut"}, {"power_method": "squaring"}, {"recip_method": "nr"}]
    serial = [render("highlight", d, 64, 64).model_rgb for d in designs]
    with ThreadPoolExecutor(4) as pool:
        parallel = list(pool.map(lambda d: render("highlight", d, 64, 64).model_rgb, designs * 2))
    for k, img in enumerate(parallel):
        assert np.array_equal(img, serial[k % 4])


@pytest.mark.parametrize("cc, flags", [("gcc", ["-O0"]), ("gcc", ["-O3", "-march=native"]), ("clang", ["-O2"])])
def test_golden_vectors_across_compilers(tmp_path, cc, flags):
    exe = tmp_path / "spanfx-sim"
    src = sorted(str(p) for p in (ROOT / "csrc" / "sim").glob("*.c")) + sorted(
        str(p) for p in (ROOT / "rtl_model").glob("*.c")) + sorted(str(p) for p in (ROOT / "csrc").glob("*.c"))
    assert shutil.which(cc), f"{cc} is needed (make tools installs it)"
    subprocess.run([cc, "-std=c11", *flags, "-o", str(exe), *src, "-lm", "-pthread"], check=True)
    for d in sorted((ROOT / "vectors").glob("*/manifest.json")):
        r = subprocess.run([str(exe), "--quiet", str(d.parent)], capture_output=True, text=True)
        assert r.returncode == 0, f"{cc} {flags} {d.parent.name}: {r.stdout}{r.stderr}"
