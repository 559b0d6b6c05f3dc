"""Area estimate and the units a scene leaves out (rtl_model/area.h)."""

import numpy as np

from pyharness import design as design_mod
from pyharness import metrics, stability
from pyharness.render import frame_metrics, model_and_reference, render
from pyharness.stream import quantise


def figures(scene, overrides=None):
    return frame_metrics(render(scene, overrides or {}, 96, 96))


def test_gouraud_scene_leaves_out_the_phong_units():
    m = figures("sphere")
    assert set(m["units_omitted"]) == {"normalise", "shader", "power", "depth", "persp"}
    assert m["units_omitted"]["normalise"] == "no Phong primitives"
    assert all(m["area_by_unit"][u] == 0 for u in m["units_omitted"])
    assert all(m["cycles_by_unit"][u] == 0 for u in m["units_omitted"])
    assert m["area_ge"] == sum(m["area_by_unit"].values())
    phong = figures("highlight")
    assert set(phong["units_omitted"]) == {"depth", "persp"} and phong["area_ge"] > 1.5 * m["area_ge"]


def test_flat_scene_needs_no_reciprocal():
    m = figures("sphere_flat")
    assert "recip" in m["units_omitted"] and m["area_by_unit"]["recip"] == 0


def test_no_specular_material_leaves_out_the_power_unit():
    d = design_mod.resolve({"width": 32, "height": 32})
    p = stability.prims(32, 32, [[[1, 1], [31, 1], [1, 31]]], 2, specular=0.0)
    s = quantise(d, p, design_mod.to_struct(d))
    a = metrics.area_figures(design_mod.to_struct(d), s)
    assert a["units_omitted"]["power"] == "no material with a specular colour" and "shader" not in a["units_omitted"]
    p2 = stability.prims(32, 32, [[[1, 1], [31, 1], [1, 31]]], 2, specular=0.5)
    a2 = metrics.area_figures(design_mod.to_struct(d), quantise(d, p2, design_mod.to_struct(d)))
    assert a2["area_ge"] > a["area_ge"] and a2["area_by_unit"]["power"] > 0


def test_area_follows_the_design():
    base = figures("highlight")["area_by_unit"]
    lanes = figures("highlight", {"pixels_per_clock": 4})["area_by_unit"]
    # four lanes: the lane adders and per-lane muxes, the step and counters shared (Yosys gives
    # about 2x, docs/rtl.md: gouraud_lanes4_nr against gouraud_rgb); a quantiser per lane
    assert 1.7 * base["span_dda"] < lanes["span_dda"] < 3 * base["span_dda"]
    assert lanes["output"] == 4 * base["output"]
    it = figures("highlight", {"norm_pipelined": False})["area_by_unit"]
    assert it["normalise"] < base["normalise"]
    big = figures("highlight", {"norm_lut_bits": 8})["area_by_unit"]
    assert big["normalise"] > base["normalise"]
    wide = figures("sphere", {"dda_frac_bits": 30})["area_by_unit"]
    assert wide["span_dda"] > figures("sphere")["area_by_unit"]["span_dda"]


def test_interpolated_lights_add_channels():
    pl = figures("point_light")["area_by_unit"]
    hl = figures("highlight")["area_by_unit"]
    # L and H: six more normal-format channels and two more normalisers per pixel
    assert pl["span_dda"] > 1.5 * hl["span_dda"] and pl["normalise"] > 2.5 * hl["normalise"]


def forced_pair(scene_or_prims, force, base=None):
    """The same frame rendered with a unit forced present (the design keys in `force`, or one
    key set true) and left out: (forced, omitted), each as (rgb, ids, metrics)."""
    force = {force: True} if isinstance(force, str) else force
    out = []
    for forced in (True, False):
        over = dict(base or {}, **(force if forced else {}))
        if isinstance(scene_or_prims, str):
            f = render(scene_or_prims, over, 96, 96)
            out.append((f.model_rgb, f.model_id, frame_metrics(f)))
        else:
            d = design_mod.resolve({"width": 32, "height": 32}, over)
            ds = design_mod.to_struct(d)
            s = quantise(d, scene_or_prims, ds)
            rgb, ids, _, _, counters, _, _ = model_and_reference(ds, s, 32, 32)
            m = dict(metrics.cost_figures(counters, d), **metrics.area_figures(ds, s))
            out.append((rgb, ids, m))
    return out


def assert_forced_costs_more(unit, forced, omitted):
    (rgb_f, ids_f, m_f), (rgb_o, ids_o, m_o) = forced, omitted
    assert np.array_equal(rgb_f, rgb_o) and np.array_equal(ids_f, ids_o)
    assert unit in m_f["units_present"] and unit in m_o["units_omitted"]
    assert m_f["area_by_unit"][unit] > 0 and m_o["area_by_unit"][unit] == 0
    assert m_o["area_ge"] < m_f["area_ge"]
    assert m_o["cycles_total"] < m_f["cycles_total"]


def test_forced_normaliser_changes_cost_not_the_image():
    # a Gouraud scene does not need the Phong path: forcing it in adds area and pipeline fill
    forced, omitted = forced_pair("sphere", "force_normalise")
    assert_forced_costs_more("normalise", forced, omitted)
    assert "shader" in forced[2]["units_present"] and "power" in forced[2]["units_omitted"]


def test_forced_power_unit_changes_cost_not_the_image():
    # a Phong triangle whose material has no specular colour does not need the power unit
    p = stability.prims(32, 32, [[[1, 1], [31, 1], [1, 31]]], 2, specular=0.0)
    forced, omitted = forced_pair(p, "force_power")
    assert_forced_costs_more("power", forced, omitted)
    assert forced[2]["units_omitted"].get("normalise") is None


def test_depth_unit_is_not_needed_by_a_single_convex_object():
    # the culled sphere never overlaps itself, so the z-buffer changes nothing but the cost
    forced, omitted = forced_pair("sphere", {"depth_test": "on"})
    assert_forced_costs_more("depth", forced, omitted)
    assert omitted[2]["units_omitted"]["depth"] == "depth_test auto: no two primitives cover a common pixel"


def assert_same_image_cheaper(forced, omitted):
    (rgb_f, ids_f, m_f), (rgb_o, ids_o, m_o) = forced, omitted
    assert np.array_equal(rgb_f, rgb_o) and np.array_equal(ids_f, ids_o)
    assert m_o["area_ge"] < m_f["area_ge"]
    assert m_o["cycles_total"] <= m_f["cycles_total"]


def test_grey_scene_needs_one_colour_channel():
    # mach_bands: flat and Gouraud cylinders of a grey material under a white light
    forced, omitted = forced_pair("mach_bands", "force_rgb")
    assert_same_image_cheaper(forced, omitted)
    grey, rgb = omitted[2]["datapaths"]["color_channels"], forced[2]["datapaths"]["color_channels"]
    assert grey["channels"] == 1 and grey["why"].startswith("grey stream")
    assert rgb["channels"] == 3 and "force_rgb" in rgb["why"]
    # a third of the colour hardware: span DDA and output quantiser, and a third of setup's products
    for unit in ("span_dda", "output"):
        assert omitted[2]["area_by_unit"][unit] < 0.5 * forced[2]["area_by_unit"][unit]
    assert omitted[2]["cycles_by_unit"]["setup"] < forced[2]["cycles_by_unit"]["setup"]
    assert omitted[2]["cycles_total"] < forced[2]["cycles_total"]
    # the Phong path too: a grey material shades one channel
    p = stability.prims(32, 32, [[[1, 1], [31, 1], [1, 31]], [[31, 1], [31, 31], [1, 31]]], 2,
                        normal=[[0.3, 0.2, 0.93], [-0.3, 0.1, 0.95], [0.1, -0.4, 0.91]] * 2)
    p.mat_ambient = np.array([[0.1, 0.1, 0.1]])
    forced, omitted = forced_pair(p, "force_rgb")
    assert_same_image_cheaper(forced, omitted)
    assert omitted[2]["area_by_unit"]["shader"] < forced[2]["area_by_unit"]["shader"]
    assert forced[0][..., 0].max() > 100  # lit, so the channels carry something


def test_a_coloured_scene_keeps_three_channels():
    m = figures("sphere")
    assert m["datapaths"]["color_channels"] == {"channels": 3,
                                                "why": "the stream carries colours with r, g, b apart"}
    # one channel apart in one vertex is enough
    col = [[0.5, 0.5, 0.5]] * 3
    grey = stability.prims(32, 32, [[[1, 1], [31, 1], [1, 31]]], 1, color=col)
    tinted = stability.prims(32, 32, [[[1, 1], [31, 1], [1, 31]]], 1, color=col[:2] + [[0.5, 0.5, 0.51]])
    d = design_mod.resolve({"width": 32, "height": 32})
    ds = design_mod.to_struct(d)
    assert metrics.area_figures(ds, quantise(d, grey, ds))["datapaths"]["color_channels"]["channels"] == 1
    assert metrics.area_figures(ds, quantise(d, tinted, ds))["datapaths"]["color_channels"]["channels"] == 3


def test_position_bits_follow_the_resolution():
    for (W, H), bits in {(64, 48): 8, (256, 256): 9, (320, 180): 10, (1280, 720): 12, (1920, 1080): 12,
                         (2048, 2048): 12, (2049, 16): 13, (8192, 64): 14}.items():
        d = design_mod.resolve({"width": W, "height": H})
        assert d["coord_int_bits"] == "auto" and design_mod.coord_int_bits(d) == bits, (W, H)
        # the least that the check allows: one bit fewer is refused
        if bits > 8:
            try:
                design_mod.resolve(d, {"coord_int_bits": bits - 1})
            except design_mod.DesignError as e:
                assert "exceed 2^(coord_int_bits-1)" in str(e)
            else:
                raise AssertionError(f"{W}x{H} accepted {bits - 1} position bits")
    # wider positions than the screen needs change the cost, never the image
    forced, omitted = forced_pair("teapot", {"coord_int_bits": 14})
    assert_same_image_cheaper(forced, omitted)
    assert omitted[2]["cycles_total"] < forced[2]["cycles_total"]
    assert omitted[2]["area_by_unit"]["setup"] < forced[2]["area_by_unit"]["setup"]
    assert omitted[2]["datapaths"]["position_bits"]["bits"] == 8
    assert omitted[2]["datapaths"]["position_bits"]["why"].startswith("auto: the least with 96x96")
    assert forced[2]["datapaths"]["position_bits"] == {"bits": 14, "why": "set by the design"}
