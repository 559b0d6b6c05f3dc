"""Golden vectors come from the render path: a render with the unit-boundary trace on draws the
same frame, ids and counters as one without (the trace observes, it never picks the code that
makes a pixel), and each committed set's pixels.hex, replayed write by write, is the frame an
untraced render of its scene and design draws."""

import json
from pathlib import Path

import numpy as np
import pytest

from pyharness import design as design_mod
from pyharness import native
from pyharness.geometry import guard_band, screen_primitives
from pyharness.render import resolve_design, run_model
from pyharness.scene import load_scene
from pyharness.stream import quantise
from pyharness.vectors import GOLDEN_DIR, golden_list

SETS = golden_list()


def stream_of(s):
    scene = load_scene(s["scene"])
    d = resolve_design(scene, s.get("design", {}), s.get("width"), s.get("height"))
    ds = design_mod.to_struct(d)
    return d, ds, quantise(d, screen_primitives(scene, d["width"], d["height"], guard_band(d)), ds)


def traced(ds, stream, W, H):
    L = native.lib()
    rgb = np.empty((H, W, 3), np.uint16)
    ids = np.empty((H, W), np.int32)
    raw = native.new_counters()
    err = native.errbuf()
    native.check(L.spanfx_render_traced(ds, stream.c_view(), native.ptr(rgb), native.ptr(ids), native.ptr(raw), err,
                                        len(err)), err, "traced")
    return rgb, ids, raw


@pytest.mark.parametrize("s", SETS, ids=[s["name"] for s in SETS])
def test_traced_and_untraced_renders_are_the_same(s):
    d, ds, stream = stream_of(s)
    W, H = d["width"], d["height"]
    a = run_model(ds, stream, W, H)
    b = traced(ds, stream, W, H)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert np.array_equal(a[2], b[2]), "counters differ between the traced and the untraced path"
    # and with the depth unit forced in, the other Gouraud path
    dd = design_mod.resolve(d, {"depth_test": "on"})
    dds = design_mod.to_struct(dd)
    a = run_model(dds, stream, W, H)
    b = traced(dds, stream, W, H)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[2], b[2])


@pytest.mark.parametrize("s", SETS, ids=[s["name"] for s in SETS])
def test_golden_pixels_are_the_untraced_render(s):
    d, ds, stream = stream_of(s)
    W, H = d["width"], d["height"]
    rgb, ids, _ = run_model(ds, stream, W, H)
    folder = GOLDEN_DIR / s["name"]
    man = json.loads((folder / "manifest.json").read_text())
    lay = man["files"]["pixels.hex"]
    assert [f["name"] for f in lay["fields"]] == ["prim", "row", "x", "r", "g", "b"]
    frame = np.zeros((H, W, 3), np.int64)
    got = np.full((H, W), -1, np.int64)
    widths = [f["bits"] for f in lay["fields"]]
    for line in (folder / "pixels.hex").read_text().split():
        v = int(line, 16)
        vals = []
        for w in reversed(widths):
            vals.append(v & ((1 << w) - 1))
            v >>= w
        prim, row, x, r, g, b = reversed(vals)
        frame[row, x] = (r, g, b)
        got[row, x] = prim
    assert np.array_equal(got, ids)
    assert np.array_equal(frame, rgb.astype(np.int64))
