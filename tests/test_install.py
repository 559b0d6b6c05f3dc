"""`pip install .` builds the C library into the package, which then runs outside the checkout."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_wheel_runs_outside_the_checkout(tmp_path):
    wheels = tmp_path / "wheels"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
                        "-w", str(wheels), str(ROOT)], capture_output=True, text=True,
                       env={k: v for k, v in os.environ.items() if k != "SPANFX_SKIP_NATIVE"})
    assert r.returncode == 0, r.stderr
    (wheel,) = wheels.glob("spanfx-*.whl")
    site = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(site),
                        str(wheel)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    code = (
        "import pyharness.native as n, pyharness.render as r, pyharness.metrics as m;"
        "print(n.library_path());"
        "f = r.render('quad');"
        "e = m.shading_error(f.model_rgb, f.model_id, f.ref_rgb, f.ref_id, 8);"
        "print(e['pixels_covered'], e['max_abs_lsb'])"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("SPANFX_LIB", "PYTHONPATH")}
    env["PYTHONPATH"] = str(site)
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    lib_line, figures = r.stdout.splitlines()
    assert lib_line.startswith(str(site)), lib_line
    covered, max_lsb = map(int, figures.split())
    assert covered > 10_000 and max_lsb <= 1
