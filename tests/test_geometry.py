"""Tests for pyharness.geometry: matrices, lighting, culling, projection, painter's order."""

import math
import time

import numpy as np
import pytest

from pyharness.geometry import (
    guard_band,
    ScreenPrims,
    look_at,
    model_matrix,
    perspective,
    screen_primitives,
    shade_vertices,
    viewport,
)
from pyharness.scene import Camera, Light, Material, Object, Scene, load_scene


def make_scene(objects, camera=None, width=200, height=100, lights=None, ambient=(0.0, 0.0, 0.0)):
    return Scene(
        name="t",
        path=None,
        width=width,
        height=height,
        camera=camera or Camera(position=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0)),
        ambient_light=ambient,
        lights=lights if lights is not None else [Light(direction=(0.0, 0.0, -1.0))],
        objects=objects,
    )


def obj_file(tmp_path, text, name="m.obj"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def prim_vertices(sp: ScreenPrims, p: int):
    a, b = sp.prim_offsets[p], sp.prim_offsets[p + 1]
    return np.stack([sp.x[a:b], sp.y[a:b], sp.z[a:b]], axis=1)


def h(p):
    return np.append(np.asarray(p, float), 1.0)


# ---------------------------------------------------------------------------
# matrices


def test_look_at_and_perspective_conventions():
    V = look_at((1, 2, 3), (1, 2, -7), (0, 1, 0))
    np.testing.assert_allclose(V @ h((1, 2, 3)), [0, 0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(V @ h((1, 2, -7)), [0, 0, -10, 1], atol=1e-12)
    np.testing.assert_allclose(V @ h((1, 3, 3)), [0, 1, 0, 1], atol=1e-12)  # up stays up
    np.testing.assert_allclose(V @ h((2, 2, 3)), [1, 0, 0, 1], atol=1e-12)  # x right
    P = perspective(90.0, 2.0, 1.0, 10.0)
    for ez, ndc_z in ((-1.0, -1.0), (-10.0, 1.0)):
        c = P @ np.array([0, 0, ez, 1.0])
        assert c[3] == pytest.approx(-ez)
        assert c[2] / c[3] == pytest.approx(ndc_z)
    c = P @ np.array([2.0, 1.0, -1.0, 1.0])  # corner of the near plane for fov 90, aspect 2
    np.testing.assert_allclose(c[:2] / c[3], [1, 1])
    with pytest.raises(ValueError):
        look_at((0, 0, 0), (0, 5, 0), (0, 1, 0))


def test_model_matrix_order():
    # X first: (0,1,0) -> (0,0,1); then Y: (0,0,1) -> (1,0,0)
    M = model_matrix((0, 0, 0), (90, 90, 0), 1.0)
    np.testing.assert_allclose(M @ h((0, 1, 0)), [1, 0, 0, 1], atol=1e-12)
    # Y then Z: (1,0,0) -Y90-> (0,0,-1) -Z90-> (0,0,-1); (0,0,1) -Y90-> (1,0,0) -Z90-> (0,1,0)
    M = model_matrix((0, 0, 0), (0, 90, 90), 1.0)
    np.testing.assert_allclose(M @ h((0, 0, 1)), [0, 1, 0, 1], atol=1e-12)
    # scale before rotation, translation last
    M = model_matrix((10, 20, 30), (0, 0, 90), (2, 3, 4))
    np.testing.assert_allclose(M @ h((1, 0, 0)), [10, 22, 30, 1], atol=1e-12)
    np.testing.assert_allclose(M @ h((0, 1, 0)), [7, 20, 30, 1], atol=1e-12)


def test_target_projects_to_image_centre():
    eye, target = (3.0, 4.0, 7.0), (0.5, 1.0, -1.0)
    V = look_at(eye, target, (0, 1, 0))
    P = perspective(40, 640 / 480, 0.1, 100)
    c = P @ V @ h(target)
    x, y, z = viewport((c[:3] / c[3])[None, :], 640, 480)
    assert x[0] == pytest.approx(320) and y[0] == pytest.approx(240)
    assert 0 < z[0] < 1


# ---------------------------------------------------------------------------
# lighting


def test_shade_vertices_model():
    mat = Material(ambient=(0.5, 0.5, 0.5), diffuse=(0.5, 0.25, 1.0), specular=(1.0, 1.0, 1.0), shininess=10)
    lights = [Light(direction=(0.0, 0.0, -1.0), color=(1.0, 1.0, 1.0), intensity=2.0)]
    N = np.array([[0, 0, 3.0], [0, 0, -1.0], [1, 0, 1.0]])  # unnormalised on purpose
    c = shade_vertices(N, np.zeros((3, 3)), mat, lights, ambient_light=(0.2, 0.2, 0.2))
    # facing the light and the viewer: ambient + 2 * (diffuse + specular); not clamped
    np.testing.assert_allclose(c[0], 0.1 + 2 * (np.array([0.5, 0.25, 1.0]) + 1.0))
    assert c[0].max() > 1.0
    # facing away: ambient only (no specular either)
    np.testing.assert_allclose(c[1], [0.1, 0.1, 0.1])
    # 45 degrees: N.L = N.H = cos 45
    k = math.cos(math.pi / 4)
    np.testing.assert_allclose(c[2], 0.1 + 2 * (np.array([0.5, 0.25, 1.0]) * k + k**10))


def test_shade_vertices_view_transform_and_half_vector():
    mat = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(1, 1, 1), shininess=1)
    # light travelling along -x in world; camera looking down -z at the origin from +x side
    V = look_at((5, 0, 0), (0, 0, 0), (0, 1, 0))  # eye -z is world -x
    lights = [Light(direction=(-1.0, 0.0, 0.0))]
    # in eye space the light is straight behind the viewer: L = (0,0,1), H = (0,0,1)
    c = shade_vertices(np.array([[0, 0, 1.0]]), np.zeros((1, 3)), mat, lights, view=V)
    np.testing.assert_allclose(c[0], [1, 1, 1])
    # a light from the side: L = (1,0,0), H = normalize(1,0,1); N = H gives full specular, N.L > 0
    lights = [Light(direction=(-1.0, 0.0, 0.0))]
    n = np.array([[1.0, 0, 1.0]])
    c = shade_vertices(n, np.zeros((1, 3)), mat, lights)  # directions already in eye space
    np.testing.assert_allclose(c[0], [1, 1, 1])


# ---------------------------------------------------------------------------
# primitives

TWO_TRIS = """v -1 -1 0
v 1 -1 0
v 0 1 0
f 1 2 3
f 1 3 2
"""


def test_backface_culling(tmp_path):
    sc = make_scene([Object(mesh=obj_file(tmp_path, TWO_TRIS))])
    sp = screen_primitives(sc)
    assert sp.stats["faces_in"] == 2
    assert sp.stats["culled_backface"] == 1 and sp.stats["prims_out"] == 1
    # the kept one is the counter-clockwise one: on screen (y down) it is clockwise
    v = prim_vertices(sp, 0)
    area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    assert area < 0
    # y down: the top vertex (world y = 1) has the smallest y; x right
    assert np.argmin(v[:, 1]) == 2 and np.argmax(v[:, 0]) == 1
    # seen from behind, the other one survives
    sc2 = make_scene(sc.objects, camera=Camera(position=(0.0, 0.0, -5.0), target=(0.0, 0.0, 0.0)))
    sp2 = screen_primitives(sc2)
    assert sp2.stats["prims_out"] == 1 and sp2.stats["culled_backface"] == 1


def test_mirroring_scale_keeps_front_faces(tmp_path):
    o = Object(mesh=obj_file(tmp_path, TWO_TRIS), scale=(-1.0, 1.0, 1.0))
    sp = screen_primitives(make_scene([o]))
    assert sp.stats["prims_out"] == 1
    # its face normal faces the viewer: lit by a headlight
    assert sp.flat_color[0].sum() > 0.5 * 3 * 0.8


def test_vertex_at_target_maps_to_centre_and_depth(tmp_path):
    text = "v 0.5 1 -1\nv 1.5 1 -1\nv 0.5 2 -1\nf 1 2 3\n"
    cam = Camera(position=(0.5, 1.0, 4.0), target=(0.5, 1.0, -1.0), fov_deg=40.0, near=0.5, far=20.0)
    sp = screen_primitives(make_scene([Object(mesh=obj_file(tmp_path, text))], camera=cam, width=320, height=200))
    assert sp.stats["prims_out"] == 1
    v = prim_vertices(sp, 0)
    assert v[0, 0] == pytest.approx(160.0) and v[0, 1] == pytest.approx(100.0)
    assert v[1, 0] > 160 and v[2, 1] < 100  # x right, y down
    assert np.all((sp.z > 0) & (sp.z < 1))
    # override of the output size
    sp2 = screen_primitives(make_scene([Object(mesh=obj_file(tmp_path, text))], camera=cam), width=64, height=48)
    assert (sp2.width, sp2.height) == (64, 48)
    assert prim_vertices(sp2, 0)[0, :2] == pytest.approx([32.0, 24.0])


def test_painters_order_back_to_front(tmp_path):
    # the near quad is listed first in the file; it must be drawn last
    text = """v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
v -2 -2 -3
v 2 -2 -3
v 2 2 -3
v -2 2 -3
f 1 2 3 4
f 5 6 7 8
"""
    sc = make_scene([Object(mesh=obj_file(tmp_path, text))])
    sp = screen_primitives(sc)
    assert sp.stats["prims_out"] == 4
    depth = [prim_vertices(sp, p)[:, 2].mean() for p in range(4)]
    assert depth == sorted(depth, reverse=True)
    assert depth[0] == depth[1] > depth[2] == depth[3]
    # ties keep stream order: fan triangles (0,1,2) then (0,2,3) of the far quad
    # first triangle is (5, 6, 7) = world (-2,-2), (2,-2), (2,2); y is down on screen
    far = prim_vertices(sp, 0)
    np.testing.assert_array_equal(np.sign(far[:, 0] - 100), [-1, 1, 1])
    np.testing.assert_array_equal(np.sign(far[:, 1] - 50), [1, 1, -1])
    np.testing.assert_allclose(prim_vertices(sp, 0)[0], prim_vertices(sp, 1)[0])
    # a second object nearer the camera comes after, even though listed first
    sc2 = make_scene([Object(mesh=obj_file(tmp_path, TWO_TRIS), translate=(0.0, 0.0, 2.0)), Object(mesh=sc.objects[0].mesh)])
    sp2 = screen_primitives(sc2)
    d2 = np.array([prim_vertices(sp2, p)[:, 2].mean() for p in range(sp2.stats["prims_out"])])
    assert np.all(np.diff(d2) <= 0)
    assert d2[-1] == min(d2)


def test_keep_polygons_and_nonconvex_split(tmp_path):
    text = """v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
v 0 -0.3 0
v 1 -1 0
v 0 1 0
v -1 -1 0
f 1 2 3 4
f 5 6 7 8
"""
    path = obj_file(tmp_path, text)
    sp = screen_primitives(make_scene([Object(mesh=path, keep_polygons=True)]))
    sizes = np.diff(sp.prim_offsets).tolist()
    assert sorted(sizes) == [3, 3, 4]  # the convex quad stays, the dart is triangulated
    assert sp.stats["faces_in"] == 3
    sp = screen_primitives(make_scene([Object(mesh=path, keep_polygons=False)]))
    assert np.diff(sp.prim_offsets).tolist() == [3, 3, 3, 3]


def test_near_and_outside_culling(tmp_path):
    tri = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n"
    path = obj_file(tmp_path, tri)
    cam = Camera(position=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), near=1.0, far=50.0)
    objs = [
        Object(mesh=path),  # visible
        Object(mesh=path, translate=(0.0, 0.0, 4.5)),  # straddles the near plane
        Object(mesh=path, translate=(0.0, 0.0, 10.0)),  # behind the camera
        Object(mesh=path, translate=(40.0, 0.0, 0.0)),  # far off to the side
        Object(mesh=path, translate=(0.0, 0.0, -60.0)),  # beyond the far plane
        Object(mesh=path, translate=(0.0, 0.0, 3.99), scale=(1.0, 100.0, 1.0)),  # crosses the guard band
    ]
    sp = screen_primitives(make_scene(objs, camera=cam))
    st = sp.stats
    assert st["faces_in"] == 6
    assert st["culled_near"] == 2
    assert st["culled_outside"] == 2
    # the one that reaches past the band is clipped to it, not dropped
    assert st["clipped_guard"] == 1 and st["guard_extra"] >= 1
    assert st["prims_out"] == 2 + st["guard_extra"]
    assert st["faces_in"] + st["guard_extra"] == (st["culled_near"] + st["culled_backface"] + st["culled_outside"]
                                                  + st["prims_out"])
    g = guard_band({"width": 200, "height": 100})
    assert np.all(np.abs(sp.x) < g) and np.all(np.abs(sp.y) < g)
    # a larger guard band takes the big one whole
    sp = screen_primitives(make_scene(objs, camera=cam), guard=1e9)
    assert sp.stats["prims_out"] == 2 and sp.stats["clipped_guard"] == 0


def test_shading_codes_colours_and_normals(tmp_path):
    mat = Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0), shininess=1)
    objs = [
        Object(shape="quad", shape_args={"size": 1.0, "tilt_deg": 45.0}, normals="file", shading="flat", material=mat, translate=(-1.0, 0.0, 0.0)),
        Object(shape="quad", shape_args={"size": 1.0, "tilt_deg": 45.0}, normals="file", shading="gouraud", material=mat),
        Object(shape="quad", shape_args={"size": 1.0, "tilt_deg": 45.0}, normals="file", shading="phong", material=mat, translate=(1.0, 0.0, 0.0)),
    ]
    sp = screen_primitives(make_scene(objs))
    assert sp.prim_shading.dtype == np.uint8
    assert sorted(sp.prim_shading.tolist()) == [0, 0, 1, 1, 2, 2]
    assert sp.prim_offsets.dtype == np.int64
    P = len(sp.prim_shading)
    V = int(sp.prim_offsets[-1])
    assert sp.x.shape == sp.y.shape == sp.z.shape == (V,)
    assert sp.color.shape == sp.normal.shape == (V, 3) and sp.flat_color.shape == (P, 3)
    for a in (sp.x, sp.y, sp.z, sp.color, sp.flat_color, sp.normal):
        assert a.dtype == np.float64
    np.testing.assert_allclose(np.linalg.norm(sp.normal, axis=1), 1.0)
    # tilted normals: vertex colours cos 45 under a head-on light; the flat colour uses the face normal (+z)
    np.testing.assert_allclose(sp.color, math.cos(math.pi / 4), atol=1e-12)
    np.testing.assert_allclose(sp.flat_color, 1.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(sp.normal[:, 0]), math.sin(math.pi / 4), atol=1e-12)


def test_teapot_builtin_front_faces():
    sc = load_scene("teapot")
    sp = screen_primitives(sc)
    st = sp.stats
    assert st["faces_in"] == 6320
    assert st["prims_out"] > 3000
    assert st["culled_near"] == 0 and st["culled_outside"] == 0
    assert np.all(np.diff(sp.prim_offsets) == 3)
    assert np.all((sp.x >= 0) & (sp.x <= sc.width) & (sp.y >= 0) & (sp.y <= sc.height))
    assert np.all((sp.z >= 0) & (sp.z <= 1))
    depth = sp.z.reshape(-1, 3).mean(axis=1)
    assert np.all(np.diff(depth) <= 0)
    # all kept triangles are front-facing on screen (clockwise with y down)
    x, y = sp.x.reshape(-1, 3), sp.y.reshape(-1, 3)
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    assert np.all(area < 0)
    # deterministic
    sp2 = screen_primitives(sc)
    np.testing.assert_array_equal(sp.x, sp2.x)
    np.testing.assert_array_equal(sp.color, sp2.color)


def test_flat_teapot_same_prims_flat_colours():
    g = screen_primitives(load_scene("teapot"))
    f = screen_primitives(load_scene("teapot_flat"))
    assert np.all(f.prim_shading == 0) and np.all(g.prim_shading == 1)
    np.testing.assert_array_equal(f.x, g.x)
    # a flat colour is close to the mean of its vertex colours but not equal to it
    mean_vc = f.color.reshape(-1, 3, 3).mean(axis=1)
    assert np.median(np.abs(f.flat_color - mean_vc)) < 0.05
    assert np.abs(f.flat_color - mean_vc).max() > 1e-4


def test_70k_triangles_fast():
    o = Object(shape="sphere", shape_args={"segments": 256, "rings": 138, "radius": 1.0})
    sc = make_scene([o], width=1280, height=720)
    from pyharness.scene import object_mesh

    object_mesh(o)  # exclude mesh building from the timing
    t0 = time.perf_counter()
    sp = screen_primitives(sc)
    elapsed = time.perf_counter() - t0
    assert sp.stats["faces_in"] > 70000
    assert elapsed < 2.0, elapsed
