"""The benchmark's comparison of builds runs and reports what bench/results.md relies on: one
fresh process per figure (bench.py --compare, which also checks that both builds drew the same
image), the median with its range over processes, and the stage units with and without counters
(bench/stages.c). Figures only, no speed is asserted (make bench measures)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))

import bench  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def builds():
    subprocess.run(["make", "-s", "build/libspanfx_nocount.so", "build/bench_stages", "build/bench_stages_nocount"],
                   cwd=ROOT, check=True)


def test_one_process_compares_two_builds():
    out = subprocess.run([sys.executable, str(ROOT / "bench" / "bench.py"), "--compare", "Phong lut_nr, Blinn, power lut",
                          "libspanfx_nocount.so"], cwd=ROOT, check=True, capture_output=True, text=True).stdout
    r = json.loads(out.strip().splitlines()[-1])
    assert set(r) == {"with_mpix_s", "without_mpix_s", "cost_percent"}
    assert r["with_mpix_s"] > 0 and r["without_mpix_s"] > 0
    assert r["cost_percent"] == pytest.approx(100 * (r["without_mpix_s"] / r["with_mpix_s"] - 1), rel=1e-9)


def test_cost_is_the_median_over_processes():
    c = bench.counters_cost("Gouraud", processes=3)
    costs = c["process_costs_percent"]
    assert c["processes"] == len(costs) == 3
    assert c["cost_percent"] == float(np.median(costs))
    assert (c["cost_min_percent"], c["cost_max_percent"]) == (min(costs), max(costs))


def test_stage_units_with_and_without_counters():
    s = bench.stage_costs(rounds=1)
    assert set(s) == {"normaliser", "shader", "quantiser"}
    assert all(c["with_ns"] > 0 and c["without_ns"] > 0 for c in s.values())


def test_thread_speedup_compares_the_two_frames():
    t = bench.thread_speedup(bench.scene_prims("teapot", 320, 180), {}, threads=2, rounds=2, block=3)
    assert t["identical"] is True and t["threads"] == 2
    assert t["one_thread_s"] > 0 and t["threads_s"] > 0
    assert t["speedup"] == pytest.approx(t["one_thread_s"] / t["threads_s"])
