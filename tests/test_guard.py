"""Nothing visible is dropped: a primitive that reaches past the guard band is clipped to it in
the geometry stage, not culled, and the engine draws every pixel an unclipped float rasterizer
draws, with the colour of the unclipped plane. Kept polygons the engine would refuse on their
position codes are triangulated on those codes."""

import numpy as np
import pytest

from pyharness import design as design_mod
from pyharness import polygons
from pyharness.geometry import guard_band, screen_primitives
from pyharness.render import render
from pyharness.scene import Camera, Light, Material, Object, Scene
from pyharness.stream import quantise, triangulate_nonconvex

W, H = 160, 120


def floor_scene(keep_polygons: bool, shading: str = "gouraud") -> Scene:
    cam = Camera(position=(0.0, 1.0, 2.0), target=(0.0, 0.2, -5.0), up=(0.0, 1.0, 0.0), fov_deg=60.0, near=0.1,
                 far=1000.0)
    mat = Material(ambient=(0.3, 0.3, 0.3), diffuse=(0.7, 0.6, 0.5), specular=(0.0, 0.0, 0.0), shininess=1)
    # a point light makes the vertex colours differ, so the planes of colour are not flat
    light = Light(type="point", position=(0.5, 3.0, -2.0), direction=(0.0, -1.0, 0.0), color=(1.0, 1.0, 1.0),
                  intensity=1.0)
    obj = Object(shape="quad_grid", shape_args={"nx": 2, "ny": 2, "size": 300.0}, rotate_deg=(-90.0, 0.0, 0.0),
                 material=mat, shading=shading, normals="file", keep_polygons=keep_polygons)
    return Scene(name="floor", path=None, width=W, height=H, camera=cam, ambient_light=(1.0, 1.0, 1.0),
                 lights=[light], objects=[obj])


def float_coverage(sp) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel centres inside the float screen primitives (any orientation, edges included), the
    distance of each centre to the nearest edge, and the float Gouraud colour of the primitive
    that covers it last (barycentric in its first triangle fan)."""
    yy, xx = np.mgrid[0:H, 0:W] + 0.5
    cov = np.zeros((H, W), bool)
    near = np.full((H, W), np.inf)
    col = np.zeros((H, W, 3))
    offs = sp.prim_offsets
    for p in range(offs.size - 1):
        a, b = offs[p], offs[p + 1]
        x, y, c = sp.x[a:b], sp.y[a:b], sp.color[a:b]
        n = b - a
        area = sum(x[k] * y[(k + 1) % n] - x[(k + 1) % n] * y[k] for k in range(n))
        s = 1.0 if area > 0 else -1.0
        inside = np.ones((H, W), bool)
        for k in range(n):
            x0, y0, x1, y1 = x[k], y[k], x[(k + 1) % n], y[(k + 1) % n]
            e = s * ((x1 - x0) * (yy - y0) - (y1 - y0) * (xx - x0))
            inside &= e >= 0
            near = np.minimum(near, np.abs(e) / np.hypot(x1 - x0, y1 - y0))
        for k in range(1, n - 1):  # the colour of the triangle of the fan that holds the centre
            i, j = k, k + 1
            d = (x[i] - x[0]) * (y[j] - y[0]) - (x[j] - x[0]) * (y[i] - y[0])
            w1 = ((xx - x[0]) * (y[j] - y[0]) - (x[j] - x[0]) * (yy - y[0])) / d
            w2 = ((x[i] - x[0]) * (yy - y[0]) - (xx - x[0]) * (y[i] - y[0])) / d
            w0 = 1 - w1 - w2
            there = inside & (w0 >= -1e-9) & (w1 >= -1e-9) & (w2 >= -1e-9)
            col[there] = (w0[there, None] * c[0] + w1[there, None] * c[i] + w2[there, None] * c[j])
        cov |= inside
    return cov, near, col


@pytest.mark.parametrize("keep", [False, True])
def test_a_quad_past_the_band_draws_what_an_unclipped_rasterizer_draws(keep):
    scene = floor_scene(keep)
    d = design_mod.resolve({"width": W, "height": H})
    g = guard_band(d)
    clipped = screen_primitives(scene, W, H, g)
    assert clipped.stats["clipped_guard"] > 0
    assert np.all(np.abs(clipped.x) < g) and np.all(np.abs(clipped.y) < g)
    whole = screen_primitives(scene, W, H, 1e15)   # the same primitives, nothing clipped
    assert whole.stats["clipped_guard"] == 0 and np.abs(whole.x).max() > g
    f = render(scene, {})
    drawn = f.model_id >= 0
    cov, near, col = float_coverage(whole)
    assert cov.sum() > 0.4 * W * H
    # only centres within rounding of an edge may differ (positions are rounded to 1/16 pixel)
    differ = drawn != cov
    assert not np.any(differ & (near > 0.1)), f"{int((differ & (near > 0.1)).sum())} pixels dropped or added"
    assert np.array_equal(f.model_id >= 0, f.ref_id >= 0)
    if not keep:
        # triangles: the pieces interpolate the plane the unclipped triangle had
        both = drawn & cov & (near > 0.5)
        code = np.rint(np.clip(col, 0, 1) * 255)
        assert np.abs(f.model_rgb[both].astype(float) - code[both]).max() <= 2


def test_only_primitives_wholly_outside_the_frame_are_culled():
    scene = floor_scene(False)
    sp = screen_primitives(scene, W, H, guard_band(design_mod.resolve({"width": W, "height": H})))
    st = sp.stats
    assert st["faces_in"] + st["clip_extra"] + st["guard_extra"] == (st["culled_near"] + st["culled_backface"]
                                                                    + st["culled_outside"] + st["prims_out"])


def test_clip_box_weights_reproduce_positions_and_attributes():
    x = np.array([-5000.0, 100.0, 30.0])
    y = np.array([10.0, 20.0, 9000.0])
    w = polygons.clip_box(x, y, 1000.0)
    assert w.shape[0] >= 3 and np.allclose(w.sum(axis=1), 1.0) and np.all(w >= -1e-12)
    px, py = w @ x, w @ y
    assert np.all(np.abs(px) <= 1000.0 + 1e-9) and np.all(np.abs(py) <= 1000.0 + 1e-9)
    # an attribute affine in screen space keeps its plane
    attr = 0.3 + 0.001 * x - 0.002 * y
    assert np.allclose(w @ attr, 0.3 + 0.001 * px - 0.002 * py)
    assert polygons.clip_box(np.array([2000.0, 3000.0, 2500.0]), np.array([0.0, 0.0, 10.0]), 1000.0).shape[0] == 0


def test_ear_clipping_covers_a_non_convex_polygon_exactly():
    # a 10-point star: every triangle inside, the areas add up to the polygon's
    ang = np.arange(10) * np.pi / 5
    r = np.where(np.arange(10) % 2 == 0, 100.0, 40.0)
    x = np.rint(r * np.cos(ang) * 16).astype(np.int64)
    y = np.rint(r * np.sin(ang) * 16).astype(np.int64)
    tris = polygons.ear_clip(x, y)
    assert len(tris) == 8
    area2 = lambda xs, ys: sum(xs[k] * ys[(k + 1) % len(xs)] - xs[(k + 1) % len(xs)] * ys[k] for k in range(len(xs)))
    total = area2(list(x), list(y))
    parts = [area2([x[a], x[b], x[c]], [y[a], y[b], y[c]]) for a, b, c in tris]
    assert sum(parts) == total and all(np.sign(p) == np.sign(total) for p in parts)


def test_a_polygon_not_convex_on_its_codes_is_triangulated_there():
    # convex in float, a reflex corner after rounding to 1/16 pixel
    from pyharness.geometry import ScreenPrims

    xs = np.array([10.0, 20.0, 15.01, 10.0])
    ys = np.array([10.0, 10.0, 10.02, 20.0])
    V, P = 4, 1
    sp = ScreenPrims(W, H, np.array([0, 4]), np.array([1], np.uint8), xs, ys, np.full(V, 0.5),
                     np.full((V, 3), 0.5), np.full((P, 3), 0.5), np.tile([0.0, 0.0, 1.0], (V, 1)))
    d = design_mod.resolve({"width": W, "height": H})
    out, split = triangulate_nonconvex(design_mod.to_struct(d), sp)
    assert split == 1 and out.prim_offsets.size - 1 == 2
    stream = quantise(d, sp, design_mod.to_struct(d))
    assert stream.polygons_split == 1 and stream.n_prims == 2
