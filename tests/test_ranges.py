"""spanfx ranges: register ranges over scenes and proposed word lengths, checked by rendering.

The ranges are checked against what the scene itself implies (a Gouraud accumulator stays
within the vertex colours it interpolates), the integer proposal against the model's own wrap
and saturation counters at that width and one bit narrower, and the fraction proposal against the
per-pixel bound and the measured error of the proposal's render."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pyharness import design as design_mod
from pyharness import ranges
from pyharness.render import frame_metrics, render

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("ranges") / "r"
    r = subprocess.run([sys.executable, "-m", "pyharness", "ranges", "sphere", "highlight", "--width", "48",
                        "--height", "48", "--margin-bits", "0", "--out", str(out)], cwd=ROOT, capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    return out, json.loads((out / "ranges.json").read_text())


def test_the_output_set_is_whole(result):
    out, r = result
    assert (out / ".spanfx-output.json").is_file() and (out / "ranges.md").is_file()
    md = (out / "ranges.md").read_text()
    for h in ("## Registers", "## First events", "## Proposal", "## Check", "## Provenance"):
        assert h in md
    prop = design_mod.load_file(out / "proposal.toml")
    assert prop["dda_int_bits"] == r["integer_bits"]["dda_int_bits"]["proposed"]
    assert (out / "proposal.toml").read_text().startswith("# design found by spanfx fit")


def test_ranges_hold_what_the_scene_implies(result):
    _, r = result
    regs = {g["register"]: g for g in r["registers"]}
    acc = regs["span_dda accumulator (colour)"]
    # sphere is Gouraud: its accumulators interpolate vertex colours (shaded, in [0, 1 + ambient]),
    # so they stay within the vertex codes' range, give or take the gradient's rounding
    f = render("sphere", {}, 48, 48)
    col = f.stream.color_q.astype(np.float64) / 2 ** f.design["color_frac_bits"]
    assert col.min() - 0.01 <= acc["min"] <= acc["max"] <= col.max() + 0.01
    assert acc["values"] >= int((f.model_id >= 0).sum())  # every fragment, every channel it carries
    for g in r["registers"]:
        if g["values"]:
            assert g["min"] <= g["max"]
            lo, hi, i = g["min"], g["max"], g["int_bits_needed"]
            assert -(2.0 ** i) <= lo and hi < 2.0 ** i and (i == 0 or not (-(2.0 ** (i - 1)) <= lo and hi < 2.0 ** (i - 1)))
            assert sum(g["log2_histogram"].values()) == g["values"]
    un = regs["normalise N' out"]
    assert -1.0 <= un["min"] and un["max"] <= 1.0 + 2 ** -10


def test_the_integer_proposal_is_the_narrowest_without_overflow(result):
    _, r = result
    for field, v in r["integer_bits"].items():
        need = v["needed"]
        assert v["proposed"] == max(need, int(design_mod.fields()[field].min))  # margin 0
        events = lambda bits: sum(sum(frame_metrics(render(sc, {field: bits}, 48, 48), flip=False)[k].get(u, 0)
                                      for k in ("wrap_events", "saturation_events") for u in ("setup", "span_dda"))
                                  for sc in ("sphere", "highlight"))
        # the ranges leave out the slivers whose setup saturates at any width: compare with the
        # widest design's count, not with zero
        widest = events(int(design_mod.fields()[field].max))
        assert events(v["proposed"]) == widest
        if need > design_mod.fields()[field].min:
            assert events(v["proposed"] - 1) > widest, field


def test_the_fraction_proposal_keeps_every_scenes_bound(result):
    _, r = result
    fr = r["fraction_bits"]
    assert fr["design"] is not None
    for c, t in zip(r["check"], fr["targets"]):
        assert c["bound_max_lsb"] <= t + 1e-9 and c["silent_error_pixels"] == 0
        assert c["max_abs_lsb"] <= c["bound_max_lsb"] + 1
        assert c["area_ge"] <= c["design_area_ge"] + 1e-6


def test_a_budget_narrows_further(tmp_path):
    loose = ranges.propose_fractions(["sphere"], {}, 48, 48, 8.0, {})
    tight = ranges.propose_fractions(["sphere"], {}, 48, 48, None, {})
    assert loose["design"] and tight["design"]
    assert sum(loose["design"].values()) < sum(tight["design"].values())
    assert loose["bounds_per_scene"][0] <= 8.0
