"""What a new user meets first (issue: sign-off-ready reports): the version, help for every
argument, "did you mean", design files that set the frame size, auto fields resolved, visibility
errors named in the headline, the files render wrote, the worst pixels, and provenance."""

import argparse
import json
import subprocess
import sys
from pathlib import Path

from pyharness import __version__, cli

ROOT = Path(__file__).resolve().parent.parent


def run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "pyharness", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=600)


def test_version():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.startswith(f"spanfx {__version__}")


def test_every_argument_has_help():
    p = cli.build_parser()
    missing = []
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sp in a.choices.items():
                missing += [f"{name} {x.dest}" for x in sp._actions if x.help is None and x.dest != "help"]
    assert missing == []


def test_a_misspelt_field_gets_a_suggestion(tmp_path):
    d = tmp_path / "d.toml"
    d.write_text("dda_frac_bit = 20\n")
    r = run("render", "quad", "--design", d, "--out", tmp_path / "o")
    assert r.returncode == 2 and "did you mean 'dda_frac_bits'?" in r.stderr


def test_the_frame_size_belongs_to_the_scene(tmp_path):
    r = run("design")
    assert r.returncode == 0 and "\nwidth =" not in r.stdout and "\nheight =" not in r.stdout
    d = tmp_path / "d.toml"
    d.write_text("width = 40\nheight = 30\n")
    r = run("render", "quad", "--design", d, "--out", tmp_path / "o")
    assert r.returncode == 0 and "warning" in r.stderr and "d.toml sets width = 40, height = 30" in r.stderr
    r = run("render", "quad", "--design", d, "--width", "20", "--out", tmp_path / "o2")
    assert "--width overrides it" in r.stderr
    assert json.loads((tmp_path / "o2" / "metrics.json").read_text())["design"]["width"] == 20


def test_render_names_visibility_errors_and_auto_fields(tmp_path):
    d = tmp_path / "d.toml"
    d.write_text("dda_frac_bits = 10\ncolor_frac_bits = 8\n")
    out = tmp_path / "o"
    r = run("render", "two_spheres", "--width", "160", "--height", "120", "--design", d, "--out", out)
    assert r.returncode == 0, r.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["design"]["depth_bits"] == "auto" and m["design_resolved"]["depth_bits"] == 10
    assert "depth_bits" in m["design_auto_fields"]
    assert m["primitive_mismatch_pixels"] > 0
    head = next(l for l in r.stdout.splitlines() if "max |error|" in l)
    assert f"visibility errors apart: {m['primitive_mismatch_pixels']:,} pixels up to {m['visibility_max_abs_lsb']} LSB" in head
    assert "depth_bits = 10" in r.stdout
    # what it wrote, all of it, and the worst pixels with what explains them
    line = r.stdout.splitlines()[0]
    for f in ("fixed.png", "reference.png", "reference.exr", "error.png", "metrics.json", "stream.npz"):
        assert f in line and (out / f).is_file()
    assert "worst pixels" in r.stdout and len(m["worst_pixels"]) == 5
    w = m["worst_pixels"][0]
    assert w["error_lsb"] == max(x["error_lsb"] for x in m["worst_pixels"])
    assert not w["same_primitive"] and "another primitive" in r.stdout
    p = m["provenance"]
    assert p["version"] == __version__ and p["scenes"][0]["name"] == "two_spheres" and len(p["scenes"][0]["sha256"]) == 64
    assert p["design"]["depth_bits"] == 10 and p["command"].startswith("spanfx render two_spheres")


def test_a_phong_render_lists_its_gouraud_files(tmp_path):
    out = tmp_path / "o"
    r = run("render", "highlight", "--width", "64", "--height", "64", "--out", out)
    assert r.returncode == 0
    assert "gouraud.png" in r.stdout.splitlines()[0] and "gouraud_error.png" in r.stdout.splitlines()[0]


def test_the_sweep_summary_has_both_fronts_and_its_provenance(tmp_path):
    sp = tmp_path / "s.toml"
    sp.write_text('[space]\nscenes = ["quad"]\nwidth = 24\nheight = 24\n[axes]\ndda_frac_bits = [12, 16, 20, 24]\n'
                  'color_frac_bits = [8, 12]\n')
    r = run("sweep", sp, "--out", tmp_path / "o", "--workers", "1")
    assert r.returncode == 0, r.stderr
    md = (tmp_path / "o" / "summary.md").read_text()
    front = md.split("against cycles")[1].split("## Best")[0]
    assert "| cycles | frame time (ms) | area (GE) |" in front and front.count("\n|") >= 3
    assert "## Provenance" in md and "spanfx sweep" in md
