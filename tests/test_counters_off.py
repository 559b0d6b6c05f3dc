"""The library built without counters (-DSPANFX_NO_COUNTERS, rtl_model/counters.h) draws the
same images: counting is observation only. make bench measures what it costs."""

import subprocess
from pathlib import Path

import numpy as np
import pytest

from pyharness import design as design_mod
from pyharness import native
from pyharness.geometry import guard_band, screen_primitives
from pyharness.scene import load_scene
from pyharness.stream import quantise

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def nocount():
    subprocess.run(["make", "-s", "build/libspanfx_nocount.so"], cwd=ROOT, check=True)
    return native.load(ROOT / "build" / "libspanfx_nocount.so")


def render_with(L, ds, stream, W, H):
    rgb, ids = np.empty((H, W, 3), np.uint16), np.empty((H, W), np.int32)
    raw, err = native.new_counters(), native.errbuf()
    view = stream.c_view()
    assert L.spanfx_render(ds, view, native.ptr(rgb), native.ptr(ids), native.ptr(raw), err,
                           len(err)) == 0, err.value
    return rgb, ids, native.counters_to_dict(raw)


@pytest.mark.parametrize("scene,over", [
    ("teapot", {}),                                    # Gouraud, depth unit (the teapot overlaps itself)
    ("teapot_flat", {"depth_test": "off"}),            # flat, stream order
    ("highlight", {}),                                 # Phong, lut_nr, lut_lerp power
    ("point_light", {"norm_method": "taylor2", "power_method": "squaring", "shade_model": "phong"}),
    ("rotated_quad", {}),                              # kept polygons
    ("quad", {"dda_int_bits": 1, "dda_frac_bits": 12, "out_round": "trunc"}),  # grey, narrow, saturating
])
def test_same_image_without_counters(nocount, scene, over):
    sc = load_scene(scene)
    d = design_mod.resolve({"width": 160, "height": 120}, over)
    ds = design_mod.to_struct(d)
    stream = quantise(d, screen_primitives(sc, 160, 120, guard_band(d)), ds)
    rgb, ids, c = render_with(native.lib(), ds, stream, 160, 120)
    rgb0, ids0, c0 = render_with(nocount, ds, stream, 160, 120)
    assert np.array_equal(rgb, rgb0) and np.array_equal(ids, ids0)
    assert c["busy"]["span_dda"] > 0 and c0["busy"]["span_dda"] == 0 and c0["pixels_shaded"] == 0
    assert sum(c0["sat"].values()) == 0
    # the frame's cycle total is a per-primitive composition and stays
    assert c0["cycles_total"] == c["cycles_total"]
