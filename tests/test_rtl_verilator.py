"""The RTL units under the compiled Verilator harness (pyharness/rtl_verilator.py,
rtl_model/verilator/harness.cpp): the same jobs as under Icarus, passing on the golden sets,
failing where they must (an altered record, a user's module with an altered rounding), and
measuring the same latency and interval as the cocotb scoreboard."""

from pathlib import Path

import pytest

from pyharness import rtl, rtl_verilator

from test_rtl import ROOT, altered_copy


def run(vec: Path, unit: str, tmp: Path, dut: Path | None = None, timing: bool = False):
    vs = rtl.VectorSet(vec)
    return [rtl_verilator.run_job(j, vs, dut, build_root=tmp, timing=timing) for j in rtl.jobs_for(vs, unit)]


@pytest.mark.parametrize("vec, units", [("highlight_lut_nr", list(rtl.UNITS)),
                                        ("two_spheres_depth", ["depth", "pixels"])])
def test_every_unit_passes_under_verilator(vec, units, tmp_path):
    done = []
    for unit in units:
        for r in run(ROOT / "vectors" / vec, unit, tmp_path):
            assert r.passed, f"{vec} {r.job.unit}: {r.message}"
            assert r.items > 0 and r.cycles >= r.items
            done.append(r.job.unit)
    assert "pixels" in done


def test_an_altered_record_fails_under_verilator(tmp_path):
    altered_copy(ROOT / "vectors" / "sphere_gouraud", tmp_path / "v", "pixels.hex", 17)
    res = run(tmp_path / "v", "pixels", tmp_path / "b")
    assert len(res) == 1 and not res[0].passed
    assert "MISMATCH pixels.hex record 17 (line 18)" in res[0].message and "field b" in res[0].message


def test_a_users_module_with_an_altered_rounding_fails_under_verilator(tmp_path):
    text = (rtl.VERILOG / "spanfx_quant.v").read_text()
    mine = tmp_path / "my_quant.v"
    mine.write_text(text.replace("ROUND == 1 ? q_up", "ROUND == 1 ? q_floor"))
    res = run(ROOT / "vectors" / "sphere_gouraud", "quant", tmp_path / "b", dut=mine)
    assert res and not res[0].passed and "field code" in res[0].message


def test_verilator_measures_what_icarus_measures(tmp_path):
    # without gaps or back-pressure both simulators see the unit's own latency and interval
    vec = ROOT / "vectors" / "highlight_lut_nr"
    vs = rtl.VectorSet(vec)
    for unit in ("normalise", "power", "recip"):
        for job in rtl.jobs_for(vs, unit):
            a = rtl.run_job(job, vs, build_root=tmp_path / "i", timing=True)
            b = rtl_verilator.run_job(job, vs, build_root=tmp_path / "v", timing=True)
            assert a.passed and b.passed, (a.message, b.message)
            assert (a.latency, a.interval, a.cycles) == (b.latency, b.interval, b.cycles), job.unit


def test_port_widths_come_from_verilators_header(tmp_path):
    h = tmp_path / "V.h"
    h.write_text("VL_IN8(&in_valid,0,0);\nVL_INW(&in_n,80,0,3);\nVL_OUT64(&out_y,39,0);\nVL_OUT(&out_c,31,0);\n")
    assert rtl_verilator.port_widths(h) == {"in_valid": 1, "in_n": 81, "out_y": 40, "out_c": 32}
