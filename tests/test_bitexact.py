"""The model's output is a function of the design and the stream only: the same frame comes
out of every build, bit for bit, and from repeated runs. The Phong stage loops are vector code
built once per x86-64 level and picked when the library loads (SPANFX_VECTORISED in
rtl_model/fixed.h), so besides -O0 the test builds each level alone (-DSPANFX_PORTABLE) for the
levels this processor runs, the baseline among them at -O3 (where gcc 12 once vectorised a loop
wrongly), and renders Gouraud scenes and Phong scenes under every normaliser method, power
method, rounding mode and specular model, with frame-constant and per-pixel lights, and a mesh
large enough for spans of every length up to past a block's vector paths."""

import hashlib
import os
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CASES = [
    ("teapot", {"recip_method": "nr", "dda_frac_bits": 14}, 96, 54),
    ("sphere", {}, 96, 54),
    ("point_light", {"norm_method": "lut_nr", "power_method": "lut"}, 64, 48),
    ("point_light", {"norm_method": "exact", "power_method": "exact", "shade_model": "phong"}, 64, 48),
] + [
    ("teapot_phong", {"norm_method": m, "power_method": p, "norm_round": r, "shade_round": r, "shade_model": s}, 96, 54)
    for m, p, r, s in [
        ("exact", "lut", "half_even", "blinn"), ("none", "lut_lerp", "trunc", "blinn"),
        ("taylor1", "squaring", "half_up", "phong"), ("taylor2", "schlick", "half_even", "blinn"),
        ("lut", "lut", "half_up", "blinn"), ("lut_lerp", "lut_lerp", "trunc", "phong"),
        ("lut_nr", "lut_lerp", "half_even", "blinn"), ("lut_nr", "exact", "trunc", "phong"),
        ("lut", "squaring", "half_even", "blinn"),
    ]
] + [
    # narrow formats: a left-shifted scaling in the normaliser, a scaled-up N.L in the shader
    ("teapot_phong", {"normal_frac_bits": 8, "normal_dda_frac_bits": 9, "norm_frac_bits": 8, "unit_frac_bits": 16,
                      "norm_sq_frac_bits": 16, "power_frac_bits": 16}, 96, 54),
    ("teapot_phong", {"unit_frac_bits": 6, "power_frac_bits": 16, "color_frac_bits": 16, "shade_frac_bits": 8}, 96, 54),
    # a mesh's spans of every length from 1 to 40 (visible runs of one id: 1 to 45), gathered
    # into blocks of many primitives
    ("teapot_phong", {"depth_test": "on"}, 960, 540),
    ("teapot", {}, 480, 270),
]

PROBE = (
    "import hashlib, sys, pyharness.render as r\n"
    "h = hashlib.sha256()\n"
    "for scene, design, w, hh in {cases!r}:\n"
    "    f = r.render(scene, design, width=w, height=hh, threads=int(sys.argv[1]))\n"
    "    h.update(f.model_rgb.tobytes() + f.model_id.tobytes() + repr(sorted(f.counters.items())).encode())\n"
    "    h.update(f.ref_rgb.tobytes() + f.ref_id.tobytes())\n"
    "print(h.hexdigest())\n"
)


def cpu_levels() -> list[str]:
    """The x86-64 levels above the baseline that this processor runs."""
    try:
        flags = set(next(l for l in Path("/proc/cpuinfo").read_text().splitlines() if l.startswith("flags")).split())
    except (OSError, StopIteration):
        return []
    levels = []
    if {"avx2", "bmi2", "fma", "movbe"} <= flags:
        levels.append("x86-64-v3")
        if {"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"} <= flags:
            levels.append("x86-64-v4")
    return levels


def build(tmp: Path, flags: list[str]) -> Path:
    cc = os.environ.get("CC") or shutil.which("cc") or "gcc"
    out = tmp / ("lib" + "_".join(f.strip("-=").replace("=", "_") for f in flags) + ".so")
    src = sorted(str(p) for p in (ROOT / "rtl_model").glob("*.c")) + sorted(str(p) for p in (ROOT / "csrc").glob("*.c"))
    subprocess.run([cc, "-std=c11", *flags, "-fPIC", "-shared", "-o", str(out), *src, "-lm", "-pthread"], check=True)
    return out


def digest(lib: Path, threads: int = 1) -> str:
    env = dict(os.environ, SPANFX_LIB=str(lib))
    r = subprocess.run([sys.executable, "-c", PROBE.format(cases=CASES), str(threads)], cwd=ROOT, env=env,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


def test_same_frames_from_every_build(tmp_path):
    flags = {"-O0 baseline": ["-O0", "-DSPANFX_PORTABLE"], "-O3 baseline": ["-O3", "-DSPANFX_PORTABLE"],
             "-O3 -march=native": ["-O3", "-march=native"]}
    flags.update({level: ["-O3", "-DSPANFX_PORTABLE", f"-march={level}"] for level in cpu_levels()})
    with ThreadPoolExecutor(os.cpu_count() or 1) as pool:
        built = dict(zip(flags, pool.map(lambda f: build(tmp_path, f), flags.values())))
    base = built.pop("-O0 baseline")
    want = digest(base)
    assert want == digest(base), "repeated run differs"
    assert digest(base, threads=3) == want, "3 threads differ"
    libs = {"default build (per-level versions, picked at load)": ROOT / "build" / "libspanfx.so", **built}
    for name, lib in libs.items():
        assert digest(lib) == want, name
    assert digest(libs["-O3 -march=native"], threads=2) == want, "-march=native on 2 threads"



def test_reference_rows_equal_pixel_walk():
    """Without a depth test the reference shades a Gouraud row, or a Phong row lit by frame
    constants, in vector loops; with one it walks pixel by pixel. On scenes whose primitives
    never overlap the two must give the same doubles, bit for bit."""
    sys.path.insert(0, str(ROOT))
    from pyharness import render

    for scene in ("sphere", "mach_bands", "rotated_quad", "highlight", "sphere_grid"):
        a = render.render(scene, {"depth_test": "off"}, width=160, height=120)
        b = render.render(scene, {"depth_test": "on"}, width=160, height=120)
        assert a.ref_rgb.tobytes() == b.ref_rgb.tobytes(), scene
        assert a.ref_id.tobytes() == b.ref_id.tobytes(), scene
        assert (a.ref_id >= 0).any(), scene
