"""spanfx trace: one pixel through the units. The model's side is checked against the frame the
render path draws, the exact side against the reference and a barycentric interpolation done
here, and "where they part" against a design narrowed at one stage."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pyharness import trace
from pyharness.render import render

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("scene,over", [("sphere", {}), ("highlight", {}), ("two_spheres", {})])
def test_the_trace_agrees_with_the_frames(scene, over):
    f = render(scene, over, 64, 64)
    ys, xs = np.nonzero(f.model_id >= 0)
    k = len(xs) // 2
    x, y = int(xs[k]), int(ys[k])
    t = trace.trace(scene, over, x, y, 64, 64)
    assert t["primitive"] == int(f.model_id[y, x])
    out = t["stages"][-1]
    assert out["model"] == f.model_rgb[y, x].astype(float).tolist()
    scale = 2 ** f.design["out_bits"] - 1
    assert np.allclose(out["exact"], f.ref_rgb[y, x] * scale)
    first = t["stages"][0]
    assert first["stage"].startswith("span_dda")
    # the exact attribute: the vertex values interpolated at the pixel centre, computed here
    s = f.stream
    p = t["primitive"]
    a, b = int(s.prim_offsets[p]), int(s.prim_offsets[p + 1])
    if b - a == 3:
        X, Y = s.x[a:b], s.y[a:b]
        M = np.array([[X[0], X[1], X[2]], [Y[0], Y[1], Y[2]], [1, 1, 1]])
        lam = np.linalg.solve(M, [x + 0.5, y + 0.5, 1])
        attr = s.normal if t["shading"] == "Phong" else s.color
        assert np.allclose(first["exact"], lam @ attr[a:b], atol=1e-9)
        # the accumulator: the exact value within the input codes' and positions' rounding, far
        # below half an output LSB at the default design
        assert max(abs(m - e) for m, e in zip(first["model"], first["exact"])) < 0.5 / scale


def test_they_part_where_the_design_is_narrow():
    assert trace.trace("sphere", {}, 32, 32, 64, 64)["parted_at"] is None
    narrow = trace.trace("sphere", {"dda_frac_bits": 8, "color_frac_bits": 6}, 32, 32, 64, 64)
    assert narrow["parted_at"].startswith("span_dda")


def test_the_cli(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pyharness", "trace", "highlight", "--pixel", "40,30", "--width", "64",
                        "--height", "64"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "normalise: N' unit normal" in r.stdout and "they part at" in r.stdout
    bad = subprocess.run([sys.executable, "-m", "pyharness", "trace", "highlight", "--pixel", "400,30", "--width", "64",
                          "--height", "64"], cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode == 2 and "outside the 64x64 frame" in bad.stderr
    bad = subprocess.run([sys.executable, "-m", "pyharness", "trace", "highlight", "--pixel", "4;3"], cwd=ROOT,
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "expected X,Y" in bad.stderr
