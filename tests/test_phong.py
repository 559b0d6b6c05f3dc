"""Phong path end to end: accuracy of the exact units, Gouraud missing a highlight, opposite
normals, cycles per method, and the normaliser table against closed forms."""

import csv
import math

import numpy as np
import pytest

from pyharness import metrics, normtable, units
from pyharness import design as design_mod
from pyharness.geometry import ScreenPrims
from pyharness.render import render, frame_metrics
from pyharness.stream import quantise
from pyharness import native

# With exact normaliser and power units and these widths, every remaining error source (boundary
# normals 2^-17, unit vectors 2^-17 per component, x 2^-17 before a power of at most 200, the
# colour sum 2^-21) adds up to well under half an 8-bit LSB, so the model must be within the
# output quantisation of the exact reference: at most 1 LSB, and exact almost everywhere.
WIDE_EXACT = {"norm_method": "exact", "power_method": "exact", "normal_frac_bits": 16, "normal_dda_frac_bits": 26,
              "unit_frac_bits": 16, "power_frac_bits": 16, "norm_sq_frac_bits": 24, "shade_frac_bits": 20,
              "color_frac_bits": 16}


def err(f):
    return metrics.shading_error(f.model_rgb, f.model_id, f.ref_rgb, f.ref_id, f.design["out_bits"])


@pytest.mark.parametrize("scene", ["teapot_phong", "highlight"])
def test_exact_units_match_reference_within_quantisation(scene):
    e = err(render(scene, WIDE_EXACT))
    assert e["coverage_mismatch_pixels"] == 0
    assert e["max_abs_lsb"] <= 1
    assert e["exact_fraction"] > 0.99


def test_gouraud_misses_the_highlight_phong_catches():
    f = render("highlight")
    m = frame_metrics(f)
    g = m["gouraud_vs_phong_reference"]
    assert g["max_abs_lsb"] > 150  # the highlight is simply absent
    assert m["max_abs_lsb"] < 40 and m["rms_lsb"] < g["rms_lsb"] / 10
    # the brightest pixel of the reference is a highlight: Phong shows it, Gouraud does not
    ref = f.ref_rgb.max(axis=2)
    j, i = np.unravel_index(np.argmax(ref), ref.shape)
    assert f.model_rgb[j, i].max() > 240 and f.gouraud_rgb[j, i].max() < 160


def test_phong_units_are_counted():
    f = render("highlight")
    busy = f.counters["busy"]
    assert busy["normalise"] > 0 and busy["shader"] > 0 and busy["power"] > 0
    g = render("sphere")
    assert g.counters["busy"]["normalise"] == 0 and g.counters["busy"]["power"] == 0


def test_iterative_units_cost_cycles():
    pipe = render("highlight", {"norm_method": "lut_nr", "norm_nr_iterations": 2})
    it = render("highlight", {"norm_method": "lut_nr", "norm_nr_iterations": 2, "norm_pipelined": False})
    assert np.array_equal(pipe.model_rgb, it.model_rgb)
    ii = units.normaliser_cost(it.design)["cycles_iterative"]
    assert ii == 12
    assert it.counters["busy"]["normalise"] == ii * pipe.counters["busy"]["normalise"]
    assert it.counters["cycles_total"] > 5 * pipe.counters["cycles_total"]
    sq = render("highlight", {"power_method": "squaring", "power_pipelined": False})
    # n = 200 = 11001000b: 7 squarings + 2 multiplies
    assert sq.counters["busy"]["power"] == 9 * pipe.counters["busy"]["power"]


def _opposite_normals_stream(d):
    # one Phong triangle whose vertex normals oppose: the interpolated normal is +z at x = 3.5,
    # -z at x = 59.5 and crosses zero on the pixel centres of column 31 (x = 31.5)
    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    prims = ScreenPrims(64, 64, np.array([0, 3]), np.array([2], np.uint8), np.array([3.5, 59.5, 3.5]),
                        np.array([4.0, 32.0, 60.0]), np.zeros(3), np.full((3, 3), 0.5), np.full((1, 3), 0.5), n,
                        prim_material=np.zeros(1, np.int32), mat_ambient=np.array([[0.25, 0.125, 0.0625]]),
                        mat_diffuse=np.array([[[0.5, 0.5, 0.5]]]), mat_specular=np.array([[[0.3, 0.3, 0.3]]]),
                        mat_shininess=np.array([16.0]), light_dir=np.array([[0.0, 0.0, 1.0]]),
                        light_half=np.array([[0.0, 0.0, 1.0]]))
    return quantise(d, prims, design_mod.to_struct(d))


def test_opposite_normals_give_ambient_and_a_counter():
    d = design_mod.resolve({"width": 64, "height": 64, "coord_int_bits": 8})
    ds = design_mod.to_struct(d)
    s = _opposite_normals_stream(d)
    L = native.lib()
    rgb, ids = np.empty((64, 64, 3), np.uint16), np.empty((64, 64), np.int32)
    raw, e = native.new_counters(), native.errbuf()
    native.check(L.spanfx_render(ds, s.c_view(), native.ptr(rgb), native.ptr(ids), native.ptr(raw), e, len(e)), e, "m")
    c = native.counters_to_dict(raw)
    assert c["norm_degenerate"] > 0
    ambient = np.rint(np.array([0.25, 0.125, 0.0625]) * 255)
    is_ambient = np.all(rgb == ambient, axis=2) & (ids >= 0)
    assert is_ambient.sum() >= c["norm_degenerate"]
    # the pixels beside the zero crossing are lit (the normal flips from +z to -z across it)
    assert (rgb[ids >= 0].max(axis=1) > ambient.max() + 50).any()


def test_units_against_numpy():
    d = design_mod.resolve({"norm_method": "exact"})
    v = np.array([[0.3, -0.4, 0.5], [0.0, 0.0, 0.9], [1e-6, 0.0, 0.0]])
    out, deg = units.normalise(d, v)
    assert deg == 1 and np.all(out[2] == 0)
    assert np.allclose(out[:2], v[:2] / np.linalg.norm(v[:2], axis=1)[:, None], atol=2.0 ** -12)
    x = np.rint(np.linspace(0, 1, 101) * 4096) / 4096  # on the uQ1.12 grid
    y = units.power(design_mod.resolve({"power_method": "exact"}), 32, x)
    assert np.max(np.abs(y - x ** 32)) <= 2.0 ** -13


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    out = tmp_path_factory.mktemp("nt")
    normtable.write(out)
    with open(out / "normtable.csv") as f:
        rows = list(csv.DictReader(f))
    return out, rows


def row(rows, method, angle, where="midpoint", **kw):
    for r in rows:
        if r["method"] == method and int(r["angle_deg"]) == angle and r["where"] == where and all(
                int(r[k]) == v for k, v in kw.items()):
            return {k: (float(v) if k not in ("method", "where") else v) for k, v in r.items()}
    raise KeyError((method, angle, kw))


@pytest.mark.parametrize("angle", [30, 60, 90, 120, 150])
def test_normtable_closed_forms(table, angle):
    _, rows = table
    c = math.cos(math.radians(angle) / 2)  # |N| at the span midpoint
    r = row(rows, "none", angle)
    assert r["length_error"] == pytest.approx(1 - c, abs=2e-4)
    assert r["diffuse_lsb"] == pytest.approx(0.5 * (1 - c) * 255, abs=0.05)
    assert r["specular32_lsb"] == pytest.approx((1 - c ** 32) * 255, abs=2.5)
    t1 = row(rows, "taylor1", angle, norm_frac_bits=16)
    x = c * (3 - c * c) / 2
    assert t1["diffuse_lsb"] == pytest.approx(0.5 * abs(1 - x) * 255, abs=0.05)
    assert t1["specular8_lsb"] == pytest.approx((1 - min(x, 1) ** 8) * 255, abs=0.5)
    t2 = row(rows, "taylor2", angle, norm_frac_bits=16)
    x2 = c * (1 - (c * c - 1) / 2 + 3 * (c * c - 1) ** 2 / 8)
    assert t2["diffuse_lsb"] == pytest.approx(0.5 * abs(1 - x2) * 255, abs=0.05)
    ex = row(rows, "exact", angle, where="span")
    assert ex["diffuse_lsb"] < 0.05 and ex["specular128_lsb"] < 5


def test_normtable_degenerate_and_costs(table):
    out, rows = table
    r = row(rows, "lut_nr", 180, norm_frac_bits=12, norm_lut_bits=6, norm_nr_iterations=2)
    assert r["degenerate"] == 1 and r["diffuse_lsb"] == pytest.approx(127.5)
    lut = row(rows, "lut", 0, norm_frac_bits=12, norm_lut_bits=6)
    assert lut["rom_bits"] == 3 * 2 ** 4 * 13 and lut["cycles_pipelined"] == 1
    assert row(rows, "none", 0)["cycles_iterative"] == 0
    assert (out / "normtable.png").stat().st_size > 10_000
    assert "| lut_nr f12 k6 it2 |" in (out / "normtable.md").read_text()


def test_point_light_interpolates_light_vectors():
    f = render("point_light", WIDE_EXACT)
    assert f.stream.light_interp.tolist() == [1]
    e = err(f)
    assert e["max_abs_lsb"] <= 1 and e["exact_fraction"] > 0.99
    g = frame_metrics(render("point_light"))["gouraud_vs_phong_reference"]
    assert g["max_abs_lsb"] > 100
    # one interpolated light: the normaliser takes three vectors per pixel (N, L, H)
    it = render("point_light", {"norm_pipelined": False})
    pipe = render("point_light")
    ii = units.normaliser_cost(it.design)["cycles_iterative"]
    assert it.counters["busy"]["normalise"] == 3 * ii * pipe.counters["busy"]["span_dda"]
    assert pipe.counters["busy"]["normalise"] == pipe.counters["busy"]["span_dda"]


def test_directional_lights_are_not_interpolated():
    f = render("highlight")
    assert f.stream.light_interp.tolist() == [0]


@pytest.mark.parametrize("light, words", [
    ('type = "point"\n', ["lights[0].position", "needs a position"]),
    ('type = "point"\nposition = [0, 1, 0]\ndirection = [0, -1, 0]\n', ["lights[0].direction"]),
    ('position = [0, 1, 0]\n', ["lights[0].position", "directional"]),
    ('type = "spot"\n', ["lights[0].type", "'directional', 'point'"]),
])
def test_light_errors(tmp_path, light, words):
    from pyharness.scene import SceneError, load_scene

    p = tmp_path / "s.toml"
    p.write_text('[image]\nwidth = 8\nheight = 8\n[camera]\nposition = [0, 0, 3]\ntarget = [0, 0, 0]\n'
                 f'[[lights]]\n{light}[[objects]]\nshape = "quad"\n')
    with pytest.raises(SceneError) as e:
        load_scene(p)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_too_many_lights(tmp_path):
    from pyharness.scene import SceneError, load_scene

    p = tmp_path / "s.toml"
    p.write_text('[image]\nwidth = 8\nheight = 8\n[camera]\nposition = [0, 0, 3]\ntarget = [0, 0, 0]\n'
                 + "[[lights]]\n" * 5 + '[[objects]]\nshape = "quad"\n')
    with pytest.raises(SceneError, match="at most 4"):
        load_scene(p)


def test_power_input_wider_than_dot_products():
    """With unit vectors at 6 fraction bits, N.L has 12; a power input of 16 bits takes it scaled
    up (shader.h), so the frame is as close to the reference as with a 12-bit power input (the
    value used unscaled would be 16 times too small: mean error 70 LSB)."""
    m = {pf: frame_metrics(render("teapot_phong", {"unit_frac_bits": 6, "power_frac_bits": pf}, width=160, height=90))
         for pf in (12, 16)}
    assert m[16]["mean_abs_lsb"] <= m[12]["mean_abs_lsb"] + 0.1
    assert m[16]["max_abs_lsb"] <= m[12]["max_abs_lsb"] + 2


def test_a_pixels_bound_is_its_own_whichever_pixels_are_bounded_with_it(tmp_path):
    """The Phong bound takes each material's pixels with that material's coefficients: on two
    Phong spheres of different materials and shininess, one with a highlight, a pixel's bound
    is the same bounded with every pixel, with its own material's alone, or with a random
    third of the frame."""
    from pyharness import bounds
    from pyharness.scene import SCENES_DIR

    text = (SCENES_DIR / "two_spheres.toml").read_text().replace('shading = "gouraud"', 'shading = "phong"')
    text = text.replace("specular = [0.0, 0.0, 0.0]\nshininess = 8", "specular = [0.6, 0.5, 0.4]\nshininess = 40", 1)
    p = tmp_path / "two.toml"
    p.write_text(text)
    f = render(str(p), {"norm_method": "taylor2", "power_method": "lut_lerp", "unit_frac_bits": 9}, gouraud=False)
    ys, xs = np.nonzero(f.model_id >= 0)
    prim = f.model_id[ys, xs]
    mat = f.stream.arrays["prim_material"][prim]
    assert set(np.unique(mat)) == {0, 1} and np.all(f.stream.arrays["prim_shading"] == 2)
    whole, gate = bounds.pixel_bounds(f.design, f.stream, ys, xs, prim, f.shade_aux)
    assert np.all(np.isfinite(whole)) and gate.any()
    rng = np.random.default_rng(3)
    for sel in (mat == 0, mat == 1, rng.random(mat.size) < 0.3):
        part, g = bounds.pixel_bounds(f.design, f.stream, ys[sel], xs[sel], prim[sel], f.shade_aux)
        assert np.array_equal(part, whole[sel]) and np.array_equal(g, gate[sel])
    # and the materials differ where it shows: the specular one's bound is the larger
    assert np.median(whole[mat == 0]) > np.median(whole[mat == 1])
