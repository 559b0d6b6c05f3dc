"""Area synthesized (pyharness/synth.py): the chip's RTL units through Yosys, the cache, the
`spanfx area` command, sweeps with area_source = "synth"; and the area model held to the
committed calibration (rtl_model/area_calibration.json: what Yosys gave over the calibration
points), per unit and in total."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pyharness import design as design_mod
from pyharness import synth

ROOT = Path(__file__).resolve().parent.parent
CAL = json.loads(synth.CALIBRATION_FILE.read_text())


def test_stat_is_read_for_the_top_module_with_its_black_boxes():
    text = """
=== $paramod$abc\\spanfx_power ===
   Number of cells:                  5
     $_NAND_                         5

=== $paramod\\spanfx_shader\\NL=1 ===
   Number of wires:                 12
   Number of cells:                 10
     $_DFF_P_                        2
     $_NAND_                         3
     $_NOR_                          1
     $_NOT_                          3
     $paramod$abc\\spanfx_power      1

=== design hierarchy ===
     $_NAND_                        99
"""
    cells = synth.parse_stat(text, "spanfx_shader")
    assert cells["$_NAND_"] == 3 and cells["$_DFF_P_"] == 2
    assert synth.ge_of(cells) == pytest.approx(3 + 1 + 3 * 2 / 3 + 2 * 17 / 3)
    with pytest.raises(synth.SynthError, match="no module spanfx_depth"):
        synth.parse_stat(text, "spanfx_depth")


def test_the_chip_becomes_rtl_units_by_its_presence():
    d = design_mod.default()
    full = {u.unit: u for u in synth.chip_units(d, synth.default_chip(d, interp_lights=1, n_lights=2))}
    assert set(full) == {"recip", "span_dda", "normalise", "shader", "power", "depth", "output"}
    assert full["normalise"].parts[0][1] == 3          # N, and L and H of the interpolated light
    assert full["power"].parts[0][1] == 2              # a power unit per light
    assert full["span_dda"].parts[0][1] == 3 + 6 + 1   # N, L, H components and z
    assert full["output"].parts[0][1] == 3
    g = {u.unit for u in synth.chip_units(d, synth.default_chip(d, phong=False, specular=False, depth=False,
                                                                color_channels=1))}
    assert g == {"recip", "span_dda", "output"}
    lanes = design_mod.resolve(d, {"pixels_per_clock": 4})
    q = {u.unit: u for u in synth.chip_units(lanes, synth.default_chip(lanes))}
    assert q["output"].parts[0][1] == 12 and q["normalise"].parts[0][1] == 4
    it = design_mod.resolve(d, {"norm_pipelined": False})
    u = {u.unit: u for u in synth.chip_units(it, synth.default_chip(it))}
    assert not u["normalise"].parts and "iterative" in u["normalise"].missing


def _small_units(d, c):
    return [u for u in synth.chip_units(d, c) if u.unit in ("span_dda", "depth", "output", "recip")]


def test_a_small_synthesis_gives_the_committed_figures(tmp_path):
    # Yosys is deterministic: the calibration's figures for the small units come back, from a
    # cache of this test's own
    pt = next(p for p in CAL["points"] if p["name"] == "gouraud_rgb")
    d = synth._point_design(pt)
    got = synth.synth_units(_small_units(d, synth.Chip(**pt["chip"])), cache=tmp_path)
    for u, s in got.items():
        assert s["ge"] == pt["units"][u]["ge"], u
        assert s["depth"] == pt["units"][u]["depth"] and s["depth"] > 0
    assert len(list(tmp_path.glob("*.json"))) == 4


def test_each_configuration_is_synthesized_once(tmp_path, monkeypatch):
    d = design_mod.default()
    c = synth.default_chip(d, phong=False, specular=False)
    synth.synth_units(_small_units(d, c), cache=tmp_path)
    # from the cache now: no Yosys needed
    monkeypatch.setenv("PATH", str(tmp_path / "nothing"))
    again = synth.synth_units(_small_units(d, c), cache=tmp_path)
    assert again["span_dda"]["ge"] > 0
    # and a configuration not cached says what is missing
    wide = design_mod.resolve(d, {"dda_frac_bits": 30})
    with pytest.raises(synth.SynthError, match="yosys is not on PATH"):
        synth.synth_units(_small_units(wide, c), cache=tmp_path)


def test_area_cli_prints_the_estimate_and_yosys_per_unit():
    r = subprocess.run([sys.executable, "-m", "pyharness", "area", "--scene", "quad", "--synth"], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    lines = {l.split()[0]: l.split() for l in r.stdout.splitlines()[2:] if l.strip()}
    for u in ("recip", "span_dda", "output"):
        assert float(lines[u][2].replace(",", "")) > 0       # yosys's GE
        assert 0.5 < float(lines[u][3]) < 2.0                # its ratio to the model's
    assert "no RTL" in " ".join(lines["setup"]) and "total" in lines
    bad = subprocess.run([sys.executable, "-m", "pyharness", "area", "nowhere.toml"], cwd=ROOT,
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "nowhere.toml" in bad.stderr


def test_a_sweep_can_take_synthesized_area(tmp_path):
    from pyharness import sweep

    space = tmp_path / "s.toml"
    space.write_text('[space]\nscenes = ["quad"]\nwidth = 32\nheight = 32\narea_source = "synth"\n'
                     '[axes]\ndda_frac_bits = [20, 24]\n')
    sp = sweep.load_space(space)
    sweep.run(sp, tmp_path / "out", workers=1, progress=False)
    df = sweep.load_results(tmp_path / "out")
    assert list(df.area_source) == ["synth", "synth"] and (df.status == "ok").all()
    for _, row in df.iterrows():
        d = design_mod.resolve(design_mod.default(), {"width": 32, "height": 32,
                                                      "dda_frac_bits": int(row["design.dda_frac_bits"])})
        _, chip = synth.chip_of_scene("quad", {"dda_frac_bits": int(row["design.dda_frac_bits"])}, 32, 32)
        syn = synth.synth_units(synth.chip_units(d, chip))
        assert row["area.span_dda"] == syn["span_dda"]["ge"] and row["area.output"] == syn["output"]["ge"]
    bad = tmp_path / "b.toml"
    bad.write_text('[space]\nscenes = ["quad"]\narea_source = "yosys"\n[axes]\ndda_frac_bits = [20]\n')
    with pytest.raises(sweep.SpaceError, match="area_source"):
        sweep.load_space(bad)


@pytest.mark.parametrize("pt", CAL["points"], ids=[p["name"] for p in CAL["points"]])
def test_the_area_model_is_within_its_calibration(pt):
    d = synth._point_design(pt)
    est = synth.estimate(d, synth.Chip(**pt["chip"]))
    units = {u: s for u, s in pt["units"].items() if not s["missing"]}
    for u, s in units.items():
        assert abs(est[u] / s["ge"] - 1) <= 0.15, f"{pt['name']} {u}: model {est[u]:.0f} GE, yosys {s['ge']:.0f}"
    tm, ts = sum(est[u] for u in units), sum(s["ge"] for s in units.values())
    assert abs(tm / ts - 1) <= 0.10


def test_the_calibration_spans_every_method_and_a_range_of_widths():
    pts = [synth._point_design(p) for p in CAL["points"]]
    assert len(pts) >= 12
    for key, values in (("norm_method", design_mod.fields()["norm_method"].choices),
                        ("power_method", design_mod.fields()["power_method"].choices),
                        ("recip_method", ("exact", "nr")), ("shade_model", ("blinn", "phong"))):
        assert {d[key] for d in pts} >= set(values), key
    assert len({d["normal_dda_frac_bits"] for d in pts}) >= 3 and len({d["pixels_per_clock"] for d in pts}) >= 3
