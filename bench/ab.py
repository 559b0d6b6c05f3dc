"""Two configurations of the model drawing one frame in turn, for the figure of a change:

    .venv/bin/python bench/ab.py teapot_phong --b-env SPANFX_NORM256=0
    .venv/bin/python bench/ab.py bunny --size 3840x2160 --b-env SPANFX_SPAN256=0
    .venv/bin/python bench/ab.py teapot --b-lib /tmp/other/build/libspanfx.so
    .venv/bin/python bench/ab.py fullscreen-phong --seconds 30

A is this checkout's build (build/libspanfx.so) with the environment as it is, changed by any
--a-env; B is the same build with --b-env set, or another build of the library (--b-lib, a
file of its own path: two loads of one path are one library), or both. The hosts this runs on
drift by tens of per cent from minute to minute, so only calls taken in turn compare: blocks of
5 calls alternate between A and B for --seconds, the first call of each block is dropped (its
caches are the other side's), and the figures are the medians over the rest. The environment
switches the model reads (SPANFX_SPAN512, SPANFX_SPAN256, SPANFX_NORM256) are read when a frame
starts, so setting them between calls is enough. Prints each side's median frame time and
Mpix/s, B's speed relative to A, and fails (exit 1) when the two drew different frames, ids or
counters: a speed figure of a different picture means nothing.

Scenes are those of pyharness (teapot, teapot_phong, bunny, ...) or the bench's full-screen pair
(fullscreen-gouraud, fullscreen-phong). A Phong scene draws with the power table, as make bench's
cases do; --design KEY=VALUE sets further design fields.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import bench  # noqa: E402
from pyharness import design as design_mod  # noqa: E402
from pyharness import native  # noqa: E402
from pyharness.stream import quantise  # noqa: E402

BLOCK = 5


def env_pairs(items: list[str], flag: str) -> dict[str, str]:
    out = {}
    for it in items:
        key, eq, val = it.partition("=")
        if not eq or not key:
            raise SystemExit(f"ab.py: {flag} {it!r}: expected NAME=VALUE")
        out[key] = val
    return out


def prims_of(scene: str, W: int, H: int):
    if scene == "fullscreen-gouraud":
        return bench.full_screen(W, H, 1)
    if scene == "fullscreen-phong":
        return bench.full_screen(W, H, 2)
    return bench.scene_prims(scene, W, H)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--size", default="1920x1080", help="WIDTHxHEIGHT (default 1920x1080)")
    ap.add_argument("--a-env", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--b-env", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--b-lib", help="another build of the library for B")
    ap.add_argument("--design", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=20.0)
    a = ap.parse_args(argv)
    try:
        W, H = (int(v) for v in a.size.lower().split("x"))
    except ValueError:
        raise SystemExit(f"ab.py: --size {a.size!r}: expected WIDTHxHEIGHT")
    envs = {"A": env_pairs(a.a_env, "--a-env"), "B": env_pairs(a.b_env, "--b-env")}
    if not envs["B"] and not a.b_lib and not envs["A"]:
        raise SystemExit("ab.py: nothing tells B from A: give --b-env, --a-env or --b-lib")
    over = {"power_method": "lut"} if "phong" in a.scene else {}
    for it in a.design:
        key, eq, val = it.partition("=")
        if not eq:
            raise SystemExit(f"ab.py: --design {it!r}: expected KEY=VALUE")
        over[key] = int(val) if val.lstrip("-").isdigit() else val
    d = design_mod.resolve(over, {"width": W, "height": H})
    ds = design_mod.to_struct(d)
    s = quantise(d, prims_of(a.scene, W, H), ds)
    view = s.c_view()
    libs = {"A": native.lib(), "B": native.load(Path(a.b_lib).resolve()) if a.b_lib else native.lib()}
    base_env = {k: os.environ.get(k) for side in envs.values() for k in side}
    rgb, ids = np.empty((H, W, 3), np.uint16), np.empty((H, W), np.int32)
    raw, err = native.new_counters(), native.errbuf()
    times: dict[str, list[float]] = {"A": [], "B": []}
    last: dict[str, tuple] = {}

    def set_env(side: str) -> None:
        for k, v in base_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        os.environ.update(envs[side])

    t_end = time.perf_counter() + a.seconds
    rnd = 0
    while time.perf_counter() < t_end or rnd < 4:
        for side in ("A", "B") if rnd % 2 == 0 else ("B", "A"):
            set_env(side)
            L = libs[side]
            for k in range(BLOCK):
                t0 = time.perf_counter()
                native.check(L.spanfx_render_threads(ds, view, native.ptr(rgb), native.ptr(ids), native.ptr(raw),
                                                     None, a.threads, err, len(err)), err, f"model {side}")
                if k:
                    times[side].append(time.perf_counter() - t0)
            last[side] = (rgb.copy(), ids.copy(), raw.copy())
        rnd += 1
    set_env("A")
    same = all(np.array_equal(x, y) for x, y in zip(last["A"], last["B"]))
    px = int((last["A"][1] >= 0).sum())
    med = {k: float(np.median(v)) for k, v in times.items()}
    for side in ("A", "B"):
        what = ", ".join(f"{k}={v}" for k, v in envs[side].items()) or "environment as it is"
        lib = a.b_lib if side == "B" and a.b_lib else "build/libspanfx.so"
        print(f"{side}: {lib}, {what}: {med[side] * 1e3:.2f} ms a frame, {px / med[side] / 1e6:.1f} Mpix/s "
              f"({len(times[side])} frames)")
    print(f"{a.scene} {W}x{H}, {a.threads} thread(s): B runs at {med['A'] / med['B']:.3f}x A's speed")
    if not same:
        print("A and B drew different frames, ids or counters", file=sys.stderr)
        return 1
    print("frames, ids and counters identical")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
