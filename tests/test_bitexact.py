"""The model's output is a function of the design and the stream only: the same frame comes
out of libraries built at -O0 and at -O3 -march=native, bit for bit, and from repeated runs."""

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

PROBE = (
    "import hashlib, numpy as np, pyharness.render as r;"
    "f = r.render('{scene}', {{'recip_method': 'nr', 'dda_frac_bits': 14}});"
    "g = r.render('{scene}');"
    "print(hashlib.sha256(f.model_rgb.tobytes() + g.model_rgb.tobytes() + f.model_id.tobytes()).hexdigest(),"
    " f.counters['cycles_total'], g.counters['cycles_total'])"
)


def build(tmp: Path, flags: list[str]) -> Path:
    cc = os.environ.get("CC") or shutil.which("cc") or "gcc"
    out = tmp / ("lib" + "_".join(f.strip("-=") for f in flags) + ".so")
    src = sorted(str(p) for p in (ROOT / "rtl_model").glob("*.c")) + sorted(str(p) for p in (ROOT / "csrc").glob("*.c"))
    subprocess.run([cc, "-std=c11", *flags, "-fPIC", "-shared", "-o", str(out), *src, "-lm"], check=True)
    return out


def digest(lib: Path, scene: str) -> str:
    env = dict(os.environ, SPANFX_LIB=str(lib))
    r = subprocess.run([sys.executable, "-c", PROBE.format(scene=scene)], cwd=ROOT, env=env, capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


def test_same_frame_across_optimisation_levels(tmp_path):
    a = build(tmp_path, ["-O0"])
    b = build(tmp_path, ["-O3", "-march=native"])
    for scene in ("teapot", "sphere"):
        da = digest(a, scene)
        assert da == digest(b, scene), scene
        assert da == digest(a, scene), "repeated run differs"
