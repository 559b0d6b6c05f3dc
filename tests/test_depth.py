"""The depth unit: visibility by z independent of stream order, matching the reference's exact
depth test; present by default exactly when primitives overlap on screen, and left out (with
its reason) when nothing overlaps or the design turns it off."""

import dataclasses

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
    _, a = run(crossing([0, 1]), {"depth_test": "on"})
    _, b = run(crossing([1, 0]), {"depth_test": "on"})
    assert np.array_equal(a[0], b[0])
    # both colours are visible: the triangles cross
    img = a[0][a[1] >= 0]
    assert (img[:, 0] > 200).sum() > 200 and (img[:, 2] > 200).sum() > 200
    assert a[4]["depth_failed"] > 100 and a[4]["busy"]["depth"] > 0
    _, c = run(crossing([0, 1]), {"depth_test": "off"})
    _, e = run(crossing([1, 0]), {"depth_test": "off"})
    assert not np.array_equal(c[0], e[0])  # without the unit the later triangle wins everywhere


def test_depth_matches_the_reference():
    for func in ("less", "greater"):
        _, (rgb, ids, ref, rids, c, _, _) = run(crossing([0, 1]), {"depth_test": "on", "depth_func": func})
        m = metrics.shading_error(rgb, ids, ref, rids, 8, depth_unit=True)
        assert m["coverage_mismatch_pixels"] == 0
        # only pixels where the two z planes are within one depth LSB may pick another winner
        assert m["primitive_mismatch_pixels"] <= 2
        assert m["max_abs_lsb"] <= 1 or m["primitive_mismatch_pixels"] > 0


def test_depth_unit_presence_and_cost():
    p = crossing([0, 1])
    d_on = design_mod.resolve({"depth_test": "on", "width": 64, "height": 64})
    d_off = design_mod.resolve({"depth_test": "off", "width": 64, "height": 64})
    on = metrics.area_figures(design_mod.to_struct(d_on), quantise(d_on, p, design_mod.to_struct(d_on)))
    off = metrics.area_figures(design_mod.to_struct(d_off), quantise(d_off, p, design_mod.to_struct(d_off)))
    assert "depth" in on["units_present"] and on["area_by_unit"]["depth"] > 0
    assert off["units_omitted"]["depth"].startswith("depth_test off")
    assert on["area_ge"] > off["area_ge"]


def test_auto_depth_unit_follows_the_overlap():
    # the crossing triangles overlap: auto builds the depth unit and draws what "on" draws
    s, auto = run(crossing([0, 1]), {})
    _, on = run(crossing([0, 1]), {"depth_test": "on"})
    assert np.array_equal(auto[0], on[0]) and np.array_equal(auto[1], on[1])
    assert np.array_equal(auto[2], on[2]) and auto[4]["busy"]["depth"] > 0
    d = design_mod.resolve({"width": 64, "height": 64})
    a = metrics.area_figures(design_mod.to_struct(d), s)
    assert "depth" in a["units_present"] and a["datapaths"]["depth"]["overlap"] is True
    # two triangles side by side do not: no depth unit, and why
    s2, alone = run(stability.prims(64, 64, [[[2, 2], [30, 2], [2, 60]], [[34, 2], [62, 2], [34, 60]]], 1), {})
    a2 = metrics.area_figures(design_mod.to_struct(d), s2)
    assert a2["units_omitted"]["depth"] == "depth_test auto: no two primitives cover a common pixel"
    assert alone[4]["busy"]["depth"] == 0 and a2["datapaths"]["depth"]["overlap"] is False


def test_overlap_is_decided_by_the_walker_coverage():
    # a closed tiling shares edges and vertices but covers every pixel once: no overlap; moving
    # a corner of one triangle into its neighbour makes them overlap
    W = H = 48
    tris = []
    for j in range(0, H, 12):
        for i in range(0, W, 12):
            tris += [[[i, j], [i + 12, j], [i, j + 12]], [[i + 12, j], [i + 12, j + 12], [i, j + 12]]]
    d = design_mod.resolve({"width": W, "height": H})
    ds = design_mod.to_struct(d)
    tiled = stability.prims(W, H, tris, 1)
    assert metrics.area_figures(ds, quantise(d, tiled, ds))["datapaths"]["depth"]["overlap"] is False
    nudged = stability.prims(W, H, tris, 1)
    nudged.x = nudged.x.copy()
    nudged.x[1] += 2.0  # the first triangle's corner (12, 0) pushed into its neighbour
    assert metrics.area_figures(ds, quantise(d, nudged, ds))["datapaths"]["depth"]["overlap"] is True
    # polygons take the same decision: a quad over a triangle, and one beside it
    quad = polygons(W, H, [[[2, 2], [40, 2], [40, 40], [2, 40]], [[30, 30], [46, 30], [30, 46]]])
    assert metrics.area_figures(ds, quantise(d, quad, ds))["datapaths"]["depth"]["overlap"] is True
    side = polygons(W, H, [[[2, 2], [20, 2], [20, 20], [2, 20]], [[20, 2], [46, 2], [20, 20]]])
    assert metrics.area_figures(ds, quantise(d, side, ds))["datapaths"]["depth"]["overlap"] is False


def polygons(W, H, shapes):
    """Gouraud primitives of any vertex count (convex, in pixels)."""
    sizes = [len(v) for v in shapes]
    V = sum(sizes)
    xy = np.array([v for shape in shapes for v in shape], float)
    p = stability.prims(W, H, [[[0, 0], [1, 0], [0, 1]]] * len(shapes), 1)
    return dataclasses.replace(p, prim_offsets=np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
                               x=xy[:, 0], y=xy[:, 1], z=np.zeros(V), color=np.full((V, 3), 0.5),
                               normal=np.tile([0.0, 0.0, 1.0], (V, 1)))


def test_mismatched_primitives_count_as_error_without_a_depth_unit():
    # the same two ids maps: without a depth unit a pixel drawn by another primitive is an error of
    # the shading figures; with one it is a depth near-tie, counted apart
    ids = np.zeros((4, 4), np.int32)
    rids = ids.copy()
    rids[0, 0] = 1
    rgb = np.zeros((4, 4, 3), np.uint16)
    ref = np.zeros((4, 4, 3))
    ref[0, 0] = 1.0
    plain = metrics.shading_error(rgb, ids, ref, rids, 8)
    depth = metrics.shading_error(rgb, ids, ref, rids, 8, depth_unit=True)
    assert plain["max_abs_lsb"] == 255 and plain["channels_measured"] == 48
    assert depth["max_abs_lsb"] == 0 and depth["channels_measured"] == 45
    assert plain["primitive_mismatch_pixels"] == depth["primitive_mismatch_pixels"] == 1
    assert plain["visibility_max_abs_lsb"] == depth["visibility_max_abs_lsb"] == 255


def test_tiling_double_hits_are_seen_through_the_depth_unit():
    # two triangles overlapping: auto builds the depth unit, and the stability tiling count still
    # sees the second fragment (written or rejected)
    _, (rgb, ids, ref, rids, c, _, _) = run(stability.prims(64, 64, [[[2, 2], [40, 2], [2, 40]],
                                                                      [[10, 10], [50, 10], [10, 50]]], 1), {})
    assert c["busy"]["depth"] > 0
    assert c["pixels_shaded"] + c["depth_failed"] - int((ids >= 0).sum()) > 100
