"""The command line: scenes, render, errors with exit status 2 and nothing written."""

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "pyharness", *args], cwd=cwd, capture_output=True, text=True)


def test_scenes_lists_builtins():
    r = run("scenes")
    assert r.returncode == 0
    names = [line.split()[0] for line in r.stdout.splitlines()]
    assert {"teapot", "teapot_flat", "sphere", "quad"} <= set(names)


def test_render_writes_and_summarises(tmp_path):
    r = run("render", "quad", "--out", str(tmp_path / "q"), "--width", "128", "--height", "96")
    assert r.returncode == 0, r.stderr
    for word in ("pixels shaded", "max |error|", "cycles", "frame time"):
        assert word in r.stdout
    m = json.loads((tmp_path / "q" / "metrics.json").read_text())
    assert m["scene"]["width"] == 128 and m["design"]["height"] == 96


def test_render_with_design_file(tmp_path):
    d = tmp_path / "d.toml"
    d.write_text('out_round = "trunc"\npixels_per_clock = 2\n')
    r = run("render", "quad", "--design", str(d), "--out", str(tmp_path / "o"))
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["design"]["out_round"] == "trunc" and m["design"]["pixels_per_clock"] == 2


def test_bad_design_fails_cleanly(tmp_path):
    d = tmp_path / "d.toml"
    d.write_text("bogus = 1\n")
    out = tmp_path / "never"
    r = run("render", "quad", "--design", str(d), "--out", str(out))
    assert r.returncode == 2
    assert "bogus" in r.stderr and str(d) in r.stderr
    assert not out.exists()


def test_unknown_scene_fails_cleanly(tmp_path):
    r = run("render", "no_such_scene", "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "no_such_scene" in r.stderr
    assert not (tmp_path / "x").exists()


def test_design_command_is_a_valid_design_file(tmp_path):
    r = run("design")
    assert r.returncode == 0
    p = tmp_path / "all.toml"
    p.write_text(r.stdout)
    from pyharness import design

    assert design.resolve(design.load_file(p)) == design.default()


def test_help_shows_an_example():
    r = run("render", "--help")
    assert r.returncode == 0 and "example:" in r.stdout
