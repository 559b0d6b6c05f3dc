"""One scene's frame rendered by the model over and over, for a profiler:

    perf record -g .venv/bin/python bench/profile_frame.py teapot 8
    perf record -g .venv/bin/python bench/profile_frame.py bunny 6 3840 2160
    perf report --no-children --sort symbol

Renders SCENE at W x H (1920x1080 unless given; Phong scenes with the power lut, as make bench's
case) for SECONDS and prints the frames and the time of one. The stream is built before the clock starts: only
spanfx_render is in the loop.
"""

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pyharness import design as design_mod  # noqa: E402
from pyharness import native  # noqa: E402
from pyharness.geometry import screen_primitives  # noqa: E402
from pyharness.scene import load_scene  # noqa: E402
from pyharness.stream import quantise  # noqa: E402


def main(scene: str, seconds: float, W: int = 1920, H: int = 1080) -> None:
    over = {"power_method": "lut"} if "phong" in scene else {}
    d = design_mod.resolve(over, {"width": W, "height": H})
    ds = design_mod.to_struct(d)
    s = quantise(d, screen_primitives(load_scene(scene), W, H), ds)
    L, view = native.lib(), s.c_view()
    rgb, ids = np.empty((H, W, 3), np.uint16), np.empty((H, W), np.int32)
    raw, err = native.new_counters(), native.errbuf()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        native.check(L.spanfx_render(ds, view, native.ptr(rgb), native.ptr(ids), native.ptr(raw), err, len(err)),
                     err, "model")
        n += 1
    print(f"{scene} {W}x{H}: {n} frames, {(time.perf_counter() - t0) / n * 1e3:.2f} ms a frame")


if __name__ == "__main__":
    a = sys.argv[1:]
    main(a[0] if a else "teapot", float(a[1]) if len(a) > 1 else 5.0, *(int(v) for v in a[2:4]))
