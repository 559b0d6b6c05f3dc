"""Design-space sweeps: local and Dask runs agree, an interrupted sweep resumes, failures are rows,
the outputs exist, and fit finds a design no field of which can shrink."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from pyharness import sweep

ROOT = Path(__file__).resolve().parent.parent

SPACE = """
[space]
sampling = "grid"
scenes = ["highlight", "sphere"]
width = 48
height = 48
batch = 3

[axes]
norm_method = ["lut", "lut_nr"]
unit_frac_bits = [8, 12]
dda_frac_bits = [16, 24]
"""


def write_space(tmp_path, text=SPACE, name="space.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def comparable(out: Path) -> pd.DataFrame:
    df = pd.read_csv(out / "results.csv").drop(columns=sweep.TIMING_COLUMNS)
    return df.sort_values(["point_id", "scene"]).reset_index(drop=True)


def test_local_and_dask_give_identical_rows(tmp_path):
    from distributed import Client, LocalCluster

    space = sweep.load_space(write_space(tmp_path))
    sweep.run(space, tmp_path / "local", workers=2, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        sweep.run(space, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    a, b = comparable(tmp_path / "local"), comparable(tmp_path / "dask")
    assert len(a) == 16 and (a.status == "ok").all()
    pd.testing.assert_frame_equal(a, b)


def test_interrupted_sweep_resumes_with_every_row_once(tmp_path):
    text = SPACE.replace('unit_frac_bits = [8, 12]', 'unit_frac_bits = [8, 9, 10, 11, 12, 13]').replace(
        "batch = 3", "batch = 1")
    path = write_space(tmp_path, text)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pyharness", "sweep", str(path), "--out", str(out), "--workers", "1"]
    p = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    results = out / "results.csv"
    deadline = time.time() + 120
    while time.time() < deadline:
        if results.exists() and results.read_text().count("\n") >= 6:
            break
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    partial = results.read_text().count("\n") - 1
    assert 0 < partial < 48, partial
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    df = pd.read_csv(results)
    assert len(df) == 48 and not df.duplicated(["point_id", "scene"]).any()
    assert (df.status == "ok").all()
    assert "rows already done" in r.stdout


def test_a_failing_point_is_a_row_and_the_sweep_goes_on(tmp_path):
    # dda_frac_bits 8 is below color_frac_bits 12: the design point is invalid
    text = SPACE.replace("dda_frac_bits = [16, 24]", "dda_frac_bits = [8, 24]")
    space = sweep.load_space(write_space(tmp_path, text))
    sweep.run(space, tmp_path / "o", workers=2, progress=False)
    df = pd.read_csv(tmp_path / "o" / "results.csv")
    bad = df[df.status == "failed"]
    assert len(bad) == 8 and bad.error.str.contains("dda_frac_bits").all()
    assert (df[df.status == "ok"]["design.dda_frac_bits"] == 24).all() and (df.status == "ok").sum() == 8


def test_outputs_and_constraints(tmp_path):
    text = SPACE + '\n[[constraints]]\nexpr = "not (norm_method == \'lut\' and unit_frac_bits == 8)"\n'
    path = write_space(tmp_path, text)
    r = subprocess.run([sys.executable, "-m", "pyharness", "sweep", str(path), "--out", str(tmp_path / "o"),
                        "--workers", "2"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    for name in ("results.csv", "results.parquet", "pareto.csv", "pareto_error_vs_cycles.png",
                 "pareto_error_vs_area.png", "summary.md"):
        assert (tmp_path / "o" / name).is_file(), name
    df = pd.read_parquet(tmp_path / "o" / "results.parquet")
    assert len(df) == 12  # 8 points, 2 dropped by the constraint, x 2 scenes
    assert {"max_abs_lsb", "cycles_total", "frame_time_ms", "area_ge", "units_present", "design.norm_method"} <= set(df)
    front = pd.read_csv(tmp_path / "o" / "pareto.csv")
    assert len(front) >= 1 and front.area_ge.is_monotonic_increasing and front.error.is_monotonic_decreasing
    assert "## Best point per method" in (tmp_path / "o" / "summary.md").read_text()


def test_lhs_and_random_sampling(tmp_path):
    for s in ("random", "lhs"):
        text = SPACE.replace('sampling = "grid"', f'sampling = "{s}"\nsamples = 5\nseed = 3').replace(
            "dda_frac_bits = [16, 24]", "dda_frac_bits = { min = 14, max = 28, step = 2 }")
        space = sweep.load_space(write_space(tmp_path, text, f"{s}.toml"))
        pts, _ = sweep.points(space)
        assert 1 <= len(pts) <= 5 and pts == sweep.points(space)[0]  # seeded: the same every time
        assert all(14 <= p["dda_frac_bits"] <= 28 for p in pts)


@pytest.mark.parametrize("text, words", [
    ("[space]\nscenes = [\"quad\"]\n[axes]\nbogus_bits = [1]\n", ["axes.bogus_bits", "unknown design field"]),
    ("[space]\nscenes = [\"quad\"]\n[axes]\ndda_frac_bits = [99]\n", ["dda_frac_bits", "out of range"]),
    ("[space]\nscenes = [\"quad\"]\nsampling = \"sobol\"\n[axes]\ndda_frac_bits = [16]\n", ["space.sampling"]),
    ("[space]\nscenes = [\"quad\"]\n[axes]\ndda_frac_bits = { min = 20, max = 10 }\n", ["axes.dda_frac_bits", "min <= max"]),
    ("[space]\nscenes = [\"quad\"]\n[axes]\ndda_frac_bits = [16]\n[[constraints]]\nexpr = \"foo > 1\"\n",
     ["constraints[0]", "unknown design field 'foo'"]),
    ("[space]\nscenes = [\"quad\"]\n[axes]\ndda_frac_bits = [16]\n[[constraints]]\nexpr = \"__import__('os')\"\n",
     ["constraints[0]", "Call"]),
    ("[space]\n[axes]\ndda_frac_bits = [16]\n", ["space.scenes"]),
    ("[space]\nscenes = [\"quad\"]\nextra = 1\n[axes]\ndda_frac_bits = [16]\n", ["space: unknown key", "extra"]),
])
def test_bad_space_files(tmp_path, text, words):
    p = write_space(tmp_path, text)
    with pytest.raises(sweep.SpaceError) as e:
        sweep.load_space(p)
    for w in words:
        assert w in str(e.value), str(e.value)
    assert str(p) in str(e.value)


def test_fit_finds_a_design_no_field_of_which_can_shrink(tmp_path):
    text = """
[space]
scenes = ["highlight"]
width = 64
height = 64
[axes]
unit_frac_bits = [8, 9, 10, 11, 12, 14, 16]
power_frac_bits = [8, 10, 12, 14, 16]
norm_lut_bits = [3, 4, 5, 6, 7, 8]
"""
    space = sweep.load_space(write_space(tmp_path, text))
    budget = "max_abs_lsb<=24"
    r = sweep.fit("highlight", budget, "area", space, 64, 64)
    assert r["metrics"]["max_abs_lsb"] <= 24
    for k, n in r["one_step_leaner"].items():
        assert n["holds"] is False or n["value"] is None, (k, n)
    # the design file it writes renders to the same figures
    from pyharness import design as design_mod
    from pyharness.render import frame_metrics, render

    out = tmp_path / "fit.toml"
    sweep.write_design_file(r["design"], out)
    m = frame_metrics(render("highlight", design_mod.load_file(out), 64, 64))
    assert m["max_abs_lsb"] == r["metrics"]["max_abs_lsb"] and m["area_ge"] == r["metrics"]["area_ge"]


def test_spellings_of_one_design_are_one_point(tmp_path):
    # coord_int_bits "auto" is 11 at 640x480, and 20 is the default normal_dda_frac_bits: four
    # spellings, two designs
    text = SPACE.replace("""norm_method = ["lut", "lut_nr"]
unit_frac_bits = [8, 12]
dda_frac_bits = [16, 24]""", """coord_int_bits = ["auto", 11]
normal_dda_frac_bits = [20, 22]""").replace("width = 48\nheight = 48", "width = 640\nheight = 480")
    space = sweep.load_space(write_space(tmp_path, text))
    pts, dropped = sweep.points(space)
    assert len(pts) == 2 and dropped == 0


def test_fit_over_a_suite_holds_on_every_scene_and_validates_apart(tmp_path):
    from pyharness.render import frame_metrics, render

    space = tmp_path / "s.toml"
    space.write_text('[space]\nscenes = ["sphere"]\n[base]\nnorm_method = "lut_nr"\n'
                     '[axes]\ndda_frac_bits = [24, 16, 12, 8]\ncolor_frac_bits = [12, 10, 8, 6]\n')
    sp = sweep.load_space(space)
    r = sweep.fit(["sphere", "quad"], "max_abs_lsb<=2", "area", sp, 40, 40, validate=["teapot"])
    assert set(r["per_scene"]) == {"sphere", "quad"} and [v["scene"] for v in r["validation"]] == ["teapot"]
    for sc in ("sphere", "quad"):  # measured again here, apart from the fit's own figures
        m = frame_metrics(render(sc, r["design"], 40, 40), flip=False)
        assert m["max_abs_lsb"] <= 2
        assert r["per_scene"][sc]["max_abs_lsb"] == m["max_abs_lsb"]
    v = frame_metrics(render("teapot", r["design"], 40, 40), flip=False)
    assert r["validation"][0]["max_abs_lsb"] == v["max_abs_lsb"]
    assert r["validation"][0]["breaks"] == ([] if v["max_abs_lsb"] <= 2 else r["validation"][0]["breaks"])
    # a suite is at least as demanding as one of its scenes
    one = sweep.fit(["sphere"], "max_abs_lsb<=2", "area", sp, 40, 40)
    assert one["metrics"]["area_ge"] <= r["metrics"]["area_ge"]


def test_fit_writes_what_produced_it(tmp_path):
    out = tmp_path / "d.toml"
    suite = tmp_path / "suite.toml"
    suite.write_text('fit = ["quad"]\nvalidate = ["sphere"]\n')
    space = tmp_path / "s.toml"
    space.write_text('[space]\nscenes = ["quad"]\n[axes]\ndda_frac_bits = [24, 16]\n')
    r = subprocess.run([sys.executable, "-m", "pyharness", "fit", "--suite", str(suite), "--space", str(space),
                        "--budget", "max_abs_lsb<=4", "--width", "32", "--height", "32", "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert text.startswith(sweep.FIT_MARKER)
    for w in ("# fitted on: quad", "# validated on: sphere", "# budget: max_abs_lsb<=4", "# command: spanfx fit",
              "# validation sphere:"):
        assert w in text, w
    assert "validate" in r.stdout and "per scene" in r.stdout


def test_a_sweep_can_carry_flip(tmp_path):
    space = tmp_path / "s.toml"
    space.write_text('[space]\nscenes = ["quad"]\nwidth = 24\nheight = 24\nflip = true\n[base]\ncolor_frac_bits = 8\n[axes]\ndda_frac_bits = [8, 24]\n')
    sweep.run(sweep.load_space(space), tmp_path / "o", workers=1, progress=False)
    df = sweep.load_results(tmp_path / "o").sort_values("design.dda_frac_bits")
    assert df.flip_mean.notna().all() and df.flip_mean.iloc[0] > df.flip_mean.iloc[1] >= 0
    off = tmp_path / "n.toml"
    off.write_text('[space]\nscenes = ["quad"]\nwidth = 24\nheight = 24\n[axes]\ndda_frac_bits = [24]\n')
    sweep.run(sweep.load_space(off), tmp_path / "p", workers=1, progress=False)
    assert sweep.load_results(tmp_path / "p").flip_mean.isna().all()
