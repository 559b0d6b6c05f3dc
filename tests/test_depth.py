"""The depth unit: visibility by z independent of stream order, matching the reference's exact
depth test; left out (with its reason) when the design turns it off."""

import numpy as np

from pyharness import design as design_mod
from pyharness import metrics, stability
from pyharness.render import frame_metrics, model_and_reference
from pyharness.stream import quantise


def crossing(order):
    """Two triangles that pierce each other: each is in front over part of the overlap."""
    tris = [[[4, 8], [60, 20], [8, 56]], [[60, 6], [6, 30], [58, 58]]]
    z = [[0.2, 0.8, 0.5], [0.1, 0.9, 0.1]]
    col = [[[1, 0, 0]] * 3, [[0, 0, 1]] * 3]
    p = stability.prims(64, 64, [tris[k] for k in order], 1, color=[col[k] for k in order])
    p.z = np.array([z[k] for k in order], float).ravel()
    return p


def run(p, over):
    d = design_mod.resolve(over, {"width": 64, "height": 64})
    ds = design_mod.to_struct(d)
    s = quantise(d, p, ds)
    return s, model_and_reference(ds, s, 64, 64)


def test_depth_makes_the_image_independent_of_stream_order():
    _, a = run(crossing([0, 1]), {"depth_test": True})
    _, b = run(crossing([1, 0]), {"depth_test": True})
    assert np.array_equal(a[0], b[0])
    # both colours are visible: the triangles cross
    img = a[0][a[1] >= 0]
    assert (img[:, 0] > 200).sum() > 200 and (img[:, 2] > 200).sum() > 200
    assert a[4]["depth_failed"] > 100 and a[4]["busy"]["depth"] > 0
    _, c = run(crossing([0, 1]), {})
    _, e = run(crossing([1, 0]), {})
    assert not np.array_equal(c[0], e[0])  # without the unit the later triangle wins everywhere


def test_depth_matches_the_reference():
    for func in ("less", "greater"):
        _, (rgb, ids, ref, rids, c, _, _) = run(crossing([0, 1]), {"depth_test": True, "depth_func": func})
        m = metrics.shading_error(rgb, ids, ref, rids, 8)
        assert m["coverage_mismatch_pixels"] == 0
        # only pixels where the two z planes are within one depth LSB may pick another winner
        assert m["primitive_mismatch_pixels"] <= 2
        assert m["max_abs_lsb"] <= 1 or m["primitive_mismatch_pixels"] > 0


def test_depth_unit_presence_and_cost():
    p = crossing([0, 1])
    d_on = design_mod.resolve({"depth_test": True, "width": 64, "height": 64})
    d_off = design_mod.resolve({"width": 64, "height": 64})
    on = metrics.area_figures(design_mod.to_struct(d_on), quantise(d_on, p, design_mod.to_struct(d_on)))
    off = metrics.area_figures(design_mod.to_struct(d_off), quantise(d_off, p, design_mod.to_struct(d_off)))
    assert "depth" in on["units_present"] and on["area_by_unit"]["depth"] > 0
    assert off["units_omitted"]["depth"].startswith("depth_test off")
    assert on["area_ge"] > off["area_ge"]
