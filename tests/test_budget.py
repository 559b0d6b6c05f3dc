"""Error-budget reports: attribution, bounds, budget check, self-contained HTML, documented keys."""

import html.parser
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from pyharness import budget
from pyharness import design as design_mod

ROOT = Path(__file__).resolve().parent.parent


def test_one_approximate_stage_carries_all_the_error():
    base = design_mod.default()
    stages = ("input", "interp", "output")
    coarse = budget.variant(base, stages)  # every stage exact ...
    coarse.update(recip_method="nr", recip_iterations=0, recip_seed_bits=3)  # ... but the reciprocal
    report, _ = budget.build("sphere", coarse, width=160, height=120)
    rows = {r["stage"]: r for r in report["attribution"]}
    design_rms = report["runs"]["design"]["rms_lsb"]
    assert design_rms > 0.5
    assert report["attribution"][0]["stage"] == "interp"
    assert rows["interp"]["only_this_stage_approximate"]["rms_lsb"] == pytest.approx(design_rms, rel=0.05)
    assert rows["interp"]["this_stage_exact"]["max_abs_lsb"] <= 1
    for s in ("input", "output"):
        assert rows[s]["only_this_stage_approximate"]["max_abs_lsb"] <= 1
        assert rows[s]["contribution_rms_lsb"] < 0.05 * design_rms


@pytest.mark.parametrize("scene", ["teapot", "sphere", "sphere_flat", "quad", "highlight", "point_light",
                                   "teapot_phong"])
def test_no_measurement_exceeds_its_bound(scene):
    report, _ = budget.build(scene, {}, width=160, height=120)
    assert report["bound_errors"] == [], [(r["stage"], r["only_this_stage_approximate"]["silent_errors"])
                                          for r in report["attribution"]]
    for r in report["attribution"]:
        al = r["only_this_stage_approximate"]
        # a sliver's saturated gradient voids the bound of its own pixels only, not the frame's
        assert r["bound_applies"], (r["stage"], al)
        assert al["checked_max_abs_lsb"] <= r["bound_lsb"] or r["gate_pixels"]


def test_teapot_phong_has_a_bound_for_every_stage_and_meets_each():
    report, _ = budget.build("teapot_phong", {})
    assert report["scene"]["width"] == 1280 and report["bound_errors"] == []
    # an affine design has no divider, so no stage of it
    assert {r["stage"] for r in report["attribution"]} == set(budget.STAGES) - {"persp"}
    for r in report["attribution"]:
        al = r["only_this_stage_approximate"]
        assert r["bound_applies"] and r["bound_lsb"] < 255, r["stage"]
        assert al["silent_pixels"] == 0 and al["checked_max_abs_lsb"] <= max(r["bound_lsb"], r["gate_bound_lsb"] or 0)


# every stage coarse enough to make an error of its own, each within a bound that applies
COARSE = {"color_frac_bits": 7, "normal_frac_bits": 8, "dda_frac_bits": 16, "normal_dda_frac_bits": 11,
          "recip_method": "nr", "recip_iterations": 0, "recip_seed_bits": 6, "norm_method": "lut",
          "norm_lut_bits": 8, "power_method": "lut", "power_lut_bits": 5, "power_frac_bits": 10, "shade_frac_bits": 8,
          "shade_round": "trunc", "out_round": "trunc", "unit_frac_bits": 10}


def test_every_stage_has_an_applicable_bound_and_an_error_of_its_own():
    report, _ = budget.build("teapot_phong", COARSE, width=160, height=120)
    exact_rms = report["runs"]["all_exact"]["rms_lsb"]
    assert report["bound_errors"] == []
    for r in report["attribution"]:
        al = r["only_this_stage_approximate"]
        assert al["rms_lsb"] > 5 * exact_rms, (r["stage"], al["rms_lsb"], exact_rms)
        assert r["bound_applies"] and al["silent_pixels"] == 0, r["stage"]


def test_the_perspective_divider_is_a_stage_of_its_own():
    """A coarse reciprocal in the divider: the persp stage carries the error, within its bound,
    and the budget's fix for it is a divider change."""
    over = {"interp": "perspective", "persp_method": "recip", "persp_recip_iterations": 0, "persp_recip_seed_bits": 3}
    report, _ = budget.build("floor", over, "max_abs_lsb<=2", width=160, height=90)
    assert "persp" in report["stages"] and report["bound_errors"] == []
    rows = {r["stage"]: r for r in report["attribution"]}
    assert report["attribution"][0]["stage"] == "persp"
    p = rows["persp"]
    assert p["bound_applies"] and p["only_this_stage_approximate"]["silent_pixels"] == 0
    assert p["only_this_stage_approximate"]["max_abs_lsb"] > 2 >= p["this_stage_exact"]["max_abs_lsb"]
    fix = next(s for s in report["budget"]["stages"] if s["stage"] == "persp")["fix"]
    assert fix and any(k.startswith("persp_") for k in fix["fields"]), fix
    affine, _ = budget.build("floor", {}, width=96, height=54)
    assert "persp" not in affine["stages"]


def test_budget_check_finds_measured_fixes():
    report, _ = budget.build("highlight", {"power_method": "lut", "power_lut_bits": 5}, "max_abs_lsb<=3",
                             width=96, height=96)
    b = report["budget"]
    assert b["design_breaks"]
    power = next(s for s in b["stages"] if s["stage"] == "power")
    assert power["breaks"] and power["fix"] is not None
    assert power["fix"]["measured"]["max_abs_lsb"] <= 3
    assert all("max_abs_lsb" in t for t in power["tried"])


def test_bad_budget_is_refused():
    with pytest.raises(ValueError, match="unknown figure 'max_err'"):
        budget.parse_budget("max_err<=1")
    with pytest.raises(ValueError, match="cannot read"):
        budget.parse_budget("max_abs_lsb=1")


class _Imgs(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.srcs, self.links = [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.srcs.append(a.get("src", ""))
        if tag in ("link", "script") or (tag == "a" and "href" in a):
            self.links.append(tag)


def test_cli_report_is_self_contained_and_documented(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pyharness", "budget", "highlight", "--budget", "max_abs_lsb<=4",
                        "--out", str(tmp_path), "--width", "96", "--height", "96"], capture_output=True, text=True,
                       cwd=ROOT)
    assert r.returncode == 0, r.stderr
    page = (tmp_path / "report.html").read_text()
    p = _Imgs()
    p.feed(page)
    assert len(p.srcs) >= 6 and all(s.startswith("data:image/png;base64,") for s in p.srcs)
    assert not p.links
    rep = json.loads((tmp_path / "report.json").read_text())
    doc = (ROOT / "docs" / "reports.md").read_text()
    keys = set(rep) | set(rep["attribution"][0]) | set(rep["budget"]) | set(rep["runs"]["design"])
    for k in keys:
        assert f"`{k}`" in doc, f"docs/reports.md does not describe {k}"
    md = (tmp_path / "report.md").read_text()
    for img in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md):
        assert (tmp_path / img).is_file()


def test_a_budget_over_a_suite(tmp_path):
    out = tmp_path / "suite"
    r = subprocess.run([sys.executable, "-m", "pyharness", "budget", "quad", "sphere", "--width", "40", "--height", "40",
                        "--budget", "max_abs_lsb<=0", "--out", str(out)], cwd=ROOT, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr
    suite = json.loads((out / "suite.json").read_text())
    assert [s["scene"] for s in suite["scenes"]] == ["quad", "sphere"]
    for s in suite["scenes"]:
        rep = json.loads((out / s["scene"] / "report.json").read_text())
        assert s["max_abs_lsb"] == rep["runs"]["design"]["max_abs_lsb"]
        assert (s["breaks"] == []) == (rep["runs"]["design"]["max_abs_lsb"] <= 0)
        assert (out / s["scene"] / "report.html").is_file()
    md = (out / "suite.md").read_text()
    worst = max(suite["scenes"], key=lambda s: (s["max_abs_lsb"], s["rms_lsb"]))
    assert f"Worst scene: {worst['scene']}" in md and "## Provenance" in md


def test_visibility_errors_are_reported_apart_and_fixes_on_the_design(tmp_path):
    d = tmp_path / "d.toml"
    d.write_text("dda_frac_bits = 10\ncolor_frac_bits = 8\n")
    out = tmp_path / "r"
    r = subprocess.run([sys.executable, "-m", "pyharness", "budget", "two_spheres", "--design", str(d), "--width", "160",
                        "--height", "120", "--budget", "max_abs_lsb<=2", "--out", str(out)], cwd=ROOT,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    rep = json.loads((out / "report.json").read_text())
    dz = rep["runs"]["design"]
    assert dz["visibility_pixels"] > 0 and dz["visibility_max_abs_lsb"] > dz["max_abs_lsb"]
    assert (out / "visibility.png").is_file()
    md = (out / "report.md").read_text()
    assert "visibility (depth precision)" in md and f"{dz['visibility_pixels']:,} pixels" in md
    assert "auto = 10" in md  # depth_bits, resolved, in the design table
    b = rep["budget"]
    for st in b["stages"]:
        if st["fix"]:
            assert "on_design" in st["fix"]
    if "with_all_fixes" in b:
        assert all(rep["design"][k] != v for k, v in b["with_all_fixes"]["fields"].items())
