"""spanfx compare: two designs side by side, figures from independent renders, the frames'
difference counted again here."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from pyharness.render import frame_metrics, render

ROOT = Path(__file__).resolve().parent.parent


def test_compare_two_designs(tmp_path):
    a, b = tmp_path / "narrow.toml", tmp_path / "trunc.toml"
    a.write_text("dda_frac_bits = 12\ncolor_frac_bits = 8\n")
    b.write_text('out_round = "trunc"\n')
    out = tmp_path / "cmp"
    r = subprocess.run([sys.executable, "-m", "pyharness", "compare", str(a), str(b), "quad", "sphere", "--width", "48",
                        "--height", "40", "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    body = json.loads((out / "compare.json").read_text())
    assert [s["scene"] for s in body["scenes"]] == ["quad", "sphere"]
    for s in body["scenes"]:
        fa = render(s["scene"], {"dda_frac_bits": 12, "color_frac_bits": 8}, 48, 40)
        fb = render(s["scene"], {"out_round": "trunc"}, 48, 40)
        for f, side in ((fa, "a"), (fb, "b")):
            m = frame_metrics(f)
            for k in ("max_abs_lsb", "rms_lsb", "cycles_total", "area_ge", "flip_mean"):
                assert s[side][k] == m[k], (s["scene"], side, k)
        drawn = (fa.model_id >= 0) | (fb.model_id >= 0)
        differ = (np.abs(fa.model_rgb.astype(int) - fb.model_rgb.astype(int)).max(axis=2) > 0) & drawn
        assert s["pixels_differing"] == int(differ.sum()) > 0
        assert (out / f"{s['scene']}_diff.png").is_file()
    assert "narrow against trunc" in (out / "compare.md").read_text()
    assert (out / ".spanfx-output.json").is_file()


def test_a_design_against_itself_differs_nowhere(tmp_path):
    a = tmp_path / "a.toml"
    a.write_text("dda_frac_bits = 20\n")
    b = tmp_path / "b.toml"
    b.write_text("dda_frac_bits = 20\n")
    out = tmp_path / "cmp"
    r = subprocess.run([sys.executable, "-m", "pyharness", "compare", str(a), str(b), "sphere", "--width", "32",
                        "--height", "32", "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "compare.json").read_text())["scenes"][0]
    assert s["pixels_differing"] == 0 and s["a"] == s["b"]
