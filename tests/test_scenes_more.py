"""Scene format additions: procedural shapes, crease-angle normals, PLY meshes, orthographic
cameras, line numbers in messages, near-plane clipping, docs/scenes.md and the newer built-in
scenes."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pyharness import metrics
from pyharness.geometry import (
    clip_polygon_near,
    look_at,
    orthographic,
    perspective,
    screen_primitives,
    shade_vertices,
    viewport,
)
from pyharness.mesh import (
    Mesh,
    MeshError,
    crease_normals,
    cube,
    cylinder,
    face_normals,
    icosphere,
    load_mesh,
    load_ply,
    quad_grid,
    torus,
    uv_sphere,
    vertex_normals,
    weld_map,
)
from pyharness.render import render, shading_error_of
from pyharness.scene import Camera, Light, Material, Object, Scene, SceneError, load_scene

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs" / "scenes.md"


def faces(m: Mesh):
    return [m.face_indices[a:b] for a, b in zip(m.face_offsets[:-1], m.face_offsets[1:])]


def face_centres(m: Mesh) -> np.ndarray:
    return np.array([m.positions[f].mean(axis=0) for f in faces(m)])


def corner_normals_match_faces(m: Mesh, vn: np.ndarray, atol=1e-12) -> bool:
    fn = face_normals(m)
    return all(np.allclose(vn[f], fn[k], atol=atol) for k, f in enumerate(faces(m)))


# ---------------------------------------------------------------------------
# procedural shapes: outward faces and analytic normals


def torus_expected_normals(p, major):
    ring = np.stack([p[:, 0], np.zeros(len(p)), p[:, 2]], axis=1)
    c = major * ring / np.linalg.norm(ring, axis=1, keepdims=True)  # nearest point of the centre line
    d = p - c
    return d / np.linalg.norm(d, axis=1, keepdims=True)


SHAPES = {
    "icosphere": lambda: icosphere(3, 1.5),
    "torus": lambda: torus(1.2, 0.4, 40, 20),
    "cylinder": lambda: cylinder(12, 0.8, 2.0, True),
    "cylinder_open": lambda: cylinder(12, 0.8, 2.0, False),
    "cube": lambda: cube(1.5),
    "quad_grid": lambda: quad_grid(5, 3, 2.0, 0.45, 7),
    "quad_grid_tilt": lambda: quad_grid(4, 4, 2.0, 0.0, 0, 30.0),
}


@pytest.mark.parametrize("name", list(SHAPES))
def test_shape_faces_point_outward_and_normals_are_unit(name):
    m = SHAPES[name]()
    assert np.all(np.isfinite(m.positions)) and m.normals is not None
    np.testing.assert_allclose(np.linalg.norm(m.normals, axis=1), 1.0, atol=1e-12)
    fn = face_normals(m)
    # every face agrees with the analytic normals of its own vertices: counter-clockwise from outside
    for k, f in enumerate(faces(m)):
        assert np.all(m.normals[f] @ fn[k] > 0.5), (name, k)
    # and the triangles the host makes of them are front faces too
    t = m.triangulated()
    tn = face_normals(t)
    assert np.all(np.einsum("ij,ij->i", tn, t.normals[t.face_indices.reshape(-1, 3)].mean(axis=1)) > 0.5)


def test_closed_shapes_enclose_the_origin_outward():
    for m in (icosphere(2), cube(2.0), cylinder(16, 1.0, 2.0, True)):
        fn = face_normals(m)
        assert np.all(np.einsum("ij,ij->i", fn, face_centres(m)) > 0), m.name
        # a closed, consistently oriented surface: every edge is used once in each direction
        e = np.concatenate([np.stack([f, np.roll(f, -1)], 1) for f in faces(m)])
        w, _ = weld_map(m.positions)
        fw = {tuple(x) for x in w[e]}
        assert all((b, a) in fw for a, b in fw)


def test_icosphere_analytic_normals_and_counts():
    for s in range(5):
        m = icosphere(s, 2.0)
        assert m.face_count == 20 * 4 ** s and m.vertex_count == 10 * 4 ** s + 2
        np.testing.assert_allclose(np.linalg.norm(m.positions, axis=1), 2.0)
        np.testing.assert_allclose(m.normals, m.positions / 2.0, atol=1e-12)
    # the computed normals converge on the analytic ones
    m = icosphere(4)
    ang = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", vertex_normals(m), m.normals), -1, 1)))
    assert ang.max() < 0.5


def test_torus_analytic_normals():
    m = torus(1.0, 0.3, 48, 24)
    assert m.face_count == 48 * 24 and np.all(m.face_sizes == 4)
    np.testing.assert_allclose(m.normals, torus_expected_normals(m.positions, 1.0), atol=1e-12)
    d = np.linalg.norm(m.positions - (m.positions - 0.3 * m.normals), axis=1)
    np.testing.assert_allclose(d, 0.3)
    ang = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", vertex_normals(m), m.normals), -1, 1)))
    assert ang.max() < 1.0
    with pytest.raises(ValueError, match="smaller than major"):
        torus(1.0, 1.0)


def test_cylinder_analytic_normals_and_split_rims():
    m = cylinder(8, 1.0, 3.0, True)
    side = np.abs(m.normals[:, 1]) < 1e-12
    radial = m.positions[side] * [1, 0, 1]
    np.testing.assert_allclose(m.normals[side], radial / np.linalg.norm(radial, axis=1, keepdims=True), atol=1e-12)
    caps = ~side
    np.testing.assert_allclose(m.normals[caps], np.sign(m.positions[caps, 1])[:, None] * [0, 1, 0])
    np.testing.assert_allclose(sorted(set(np.round(m.positions[:, 1], 12))), [-1.5, 1.5])
    assert m.face_count == 8 + 2 * 8
    # the rims are separate vertices: welding brings them together, a crease keeps them apart
    smooth = vertex_normals(m)
    rim = side & (np.abs(m.positions[:, 1]) == 1.5)
    assert np.all(np.abs(smooth[rim, 1]) > 0.1)  # bent toward the caps
    split, vn, sharp = crease_normals(m, "area", 60)
    assert sharp == 16  # the two rims; the 45-degree side edges stay smooth
    on_side = np.zeros(split.vertex_count, bool)
    for f in faces(split)[:8]:
        on_side[f] = True
    np.testing.assert_allclose(vn[on_side, 1], 0.0, atol=1e-12)
    open_cyl = cylinder(8, caps=False)
    assert open_cyl.face_count == 8 and open_cyl.vertex_count == 16


def test_cube_shape_normals_are_face_normals():
    m = cube(3.0)
    np.testing.assert_allclose(np.abs(m.positions), 1.5)
    assert corner_normals_match_faces(m, m.normals)
    assert m.face_count == 6 and m.vertex_count == 24


def test_quad_grid_jitter_seeded_and_fans_stay_inside():
    a, b, c = quad_grid(6, 4, 2.0, 0.45, 3), quad_grid(6, 4, 2.0, 0.45, 3), quad_grid(6, 4, 2.0, 0.45, 4)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert not np.array_equal(a.positions, c.positions)
    flat = quad_grid(6, 4, 2.0)
    moved = np.any(a.positions != flat.positions, axis=1)
    border = (np.abs(np.abs(flat.positions[:, 0]) - 1) < 1e-12) | (np.abs(np.abs(flat.positions[:, 1]) - 1) < 1e-12)
    assert moved[~border].all() and not moved[border].any()
    shift = np.abs(a.positions - flat.positions)[:, :2] / [2.0 / 6, 2.0 / 4]
    assert shift.max() <= 0.45 + 1e-12
    np.testing.assert_allclose(a.normals, [[0, 0, 1]] * a.vertex_count)
    # area is conserved and every fan triangle faces +z (none folds over)
    t = a.triangulated()
    tn = np.cross(t.positions[t.face_indices[1::3]] - t.positions[t.face_indices[::3]],
                  t.positions[t.face_indices[2::3]] - t.positions[t.face_indices[::3]])
    assert np.all(tn[:, 2] > 0)
    assert 0.5 * tn[:, 2].sum() == pytest.approx(4.0)
    # tilt: normals bent away from the centre by tilt_deg at the middle of each side
    g = quad_grid(2, 2, 2.0, tilt_deg=30.0)
    mid = np.all(np.isclose(g.positions, [1.0, 0.0, 0.0]), axis=1)
    np.testing.assert_allclose(g.normals[mid][0], [math.sin(math.radians(30)), 0, math.cos(math.radians(30))])


# ---------------------------------------------------------------------------
# crease angle


def welded_cube() -> Mesh:
    c = cube(2.0)
    ids, _ = weld_map(c.positions)
    first = np.unique(ids, return_index=True)[1]
    return Mesh(c.positions[first], c.face_offsets, ids[c.face_indices], name="cube8")


@pytest.mark.parametrize("mode", ["area", "angle", "average"])
@pytest.mark.parametrize("crease", [0.0, 30.0, 89.0])
def test_crease_keeps_cube_faces_flat(mode, crease):
    for m in (cube(2.0), welded_cube()):
        smooth = vertex_normals(m, mode)
        assert not corner_normals_match_faces(m, smooth, atol=1e-3)  # the corners are averaged
        split, vn, sharp = crease_normals(m, mode, crease)
        assert sharp == 12 and split.vertex_count == 24
        assert corner_normals_match_faces(split, vn)
        np.testing.assert_array_equal(split.positions[split.face_indices], m.positions[m.face_indices])


@pytest.mark.parametrize("mode", ["area", "angle", "average"])
def test_crease_leaves_smooth_sphere_unsplit(mode):
    for m in (uv_sphere(24, 12), icosphere(2)):
        split, vn, sharp = crease_normals(m, mode, 30.0)
        assert sharp == 0 and split.vertex_count == m.vertex_count
        np.testing.assert_allclose(vn[split.face_indices], vertex_normals(m, mode)[m.face_indices], atol=1e-12)
    # below the angle between neighbouring faces everything splits (the pole fans meet at ~2 degrees)
    split, vn, sharp = crease_normals(uv_sphere(24, 12), mode, 1.0)
    assert sharp > 0 and corner_normals_match_faces(split, vn)


def test_crease_ignores_duplicated_seam_vertices():
    # a polygon soup: every face has its own copies of its vertices (a seam along every edge, like
    # the teapot's patch seams); the edges are found between welded positions, so nothing splits
    m = uv_sphere(24, 12)
    soup = Mesh(m.positions[m.face_indices], m.face_offsets, np.arange(m.face_indices.size), name="soup")
    split, vn, sharp = crease_normals(soup, "area", 30.0)
    assert sharp == 0
    np.testing.assert_allclose(vn[split.face_indices], vertex_normals(m)[m.face_indices], atol=1e-12)
    # while a crease below the faces' angles splits them all apart
    _, vn5, sharp5 = crease_normals(soup, "area", 1.0)
    assert sharp5 == crease_normals(m, "area", 1.0)[2] > 0


def test_crease_internal_diagonals_of_polygons_are_not_edges():
    # a bent quad: as one polygon it has no interior edge; triangulated, its diagonal is a 40-degree fold
    a = math.radians(20)
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
    pos[[1, 3], 2] = math.tan(a)  # lifts two opposite corners
    poly = Mesh(pos, [0, 4], [0, 1, 2, 3])
    _, _, sharp_poly = crease_normals(poly, "area", 10.0)
    _, _, sharp_tri = crease_normals(poly.triangulated(), "area", 10.0)
    assert sharp_poly == 0 and sharp_tri == 1


def obj_text(m: Mesh) -> str:
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in m.positions]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in faces(m)]
    return "\n".join(lines) + "\n"


def test_crease_through_the_scene_gives_flat_cube_faces(tmp_path):
    (tmp_path / "cube.obj").write_text(obj_text(welded_cube()))
    base = Scene("t", None, 120, 120, Camera(position=(3.0, 2.5, 4.0), target=(0.0, 0.0, 0.0)), (0, 0, 0),
                 [Light(direction=(-0.3, -0.5, -1.0))], [])
    for crease, flat_expected in ((None, False), (40.0, True)):
        obj = Object(mesh=str(tmp_path / "cube.obj"), crease_deg=crease)
        sp = screen_primitives(Scene(**{**base.__dict__, "objects": [obj]}))
        assert sp.stats["prims_out"] == 6  # three faces seen, two triangles each
        n = sp.normal.reshape(-1, 3, 3)
        same = np.all(np.abs(n - n[:, :1]) < 1e-9, axis=(1, 2))
        assert same.all() == flat_expected
        if crease is not None:
            assert sp.stats["sharp_edges"] == 12


# ---------------------------------------------------------------------------
# PLY meshes


def write_ply(path, verts, face_lists, text=True, normals=None, extra_element=False):
    import plyfile

    vd = [("x", "f8"), ("y", "f8"), ("z", "f8")] + ([("nx", "f4"), ("ny", "f4"), ("nz", "f4")] if normals is not None else [])
    v = np.empty(len(verts), dtype=vd)
    v["x"], v["y"], v["z"] = np.asarray(verts, float).T
    if normals is not None:
        v["nx"], v["ny"], v["nz"] = np.asarray(normals, float).T
    f = np.empty(len(face_lists), dtype=[("vertex_indices", "O")])
    f["vertex_indices"] = [np.asarray(x, dtype=np.int32) for x in face_lists]
    els = [plyfile.PlyElement.describe(v, "vertex"), plyfile.PlyElement.describe(f, "face")]
    if extra_element:
        e = np.zeros(2, dtype=[("a", "i4")])
        els.insert(0, plyfile.PlyElement.describe(e, "edge"))
    plyfile.PlyData(els, text=text).write(str(path))
    return path


SQUARE = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0]]


@pytest.mark.parametrize("text", [True, False])
def test_ply_loads_polygons_and_normals(tmp_path, text):
    p = write_ply(tmp_path / "m.ply", SQUARE, [[0, 1, 2, 3], [1, 4, 2]], text=text, normals=[[0, 0, 1]] * 5,
                  extra_element=True)
    m = load_ply(p)
    assert m.name == "m" and m.vertex_count == 5 and m.face_count == 2
    assert m.face_sizes.tolist() == [4, 3]
    np.testing.assert_array_equal(m.positions, SQUARE)
    np.testing.assert_array_equal(m.face_indices, [0, 1, 2, 3, 1, 4, 2])
    np.testing.assert_allclose(m.normals, [[0, 0, 1]] * 5)
    assert load_mesh(p).face_count == 2  # chosen by the suffix
    m2 = load_ply(write_ply(tmp_path / "n.ply", SQUARE, [[0, 1, 2]], text=text))
    assert m2.normals is None


def test_ply_mesh_in_a_scene(tmp_path):
    write_ply(tmp_path / "tri.ply", [[-1, -1, 0], [1, -1, 0], [0, 1, 0]], [[0, 1, 2]], text=False)
    (tmp_path / "s.toml").write_text('[image]\nwidth = 32\nheight = 32\n[camera]\nposition = [0, 0, 3]\n'
                                     'target = [0, 0, 0]\n[[lights]]\n[[objects]]\nmesh = "tri.ply"\n')
    s = load_scene(tmp_path / "s.toml")
    sp = screen_primitives(s)
    assert sp.stats["prims_out"] == 1


def ply_ascii(body_vertex, body_face, nv=3, nf=1, props="property float x\nproperty float y\nproperty float z\n"):
    return (f"ply\nformat ascii 1.0\nelement vertex {nv}\n{props}element face {nf}\n"
            f"property list uchar int vertex_indices\nend_header\n{body_vertex}{body_face}")


GOOD_V = "0 0 0\n1 0 0\n0 1 0\n"


@pytest.mark.parametrize(
    "content,words",
    [
        (ply_ascii(GOOD_V, "3 0 1 7\n"), [":13: element 'face' row 0", "face index 7 out of range", "3 vertices"]),
        (ply_ascii(GOOD_V, "3 0 1 2\n3 0 -1 2\n", nf=2), [":14: element 'face' row 1", "face index -1 out of range"]),
        (ply_ascii("0 0 0\n1 nan 0\n0 1 0\n", "3 0 1 2\n"), [":11: element 'vertex' row 1", "non-finite coordinate"]),
        (ply_ascii("0 0 0\n1 inf 0\n0 1 0\n", "3 0 1 2\n"), [":11: element 'vertex' row 1", "non-finite"]),
        (ply_ascii(GOOD_V, "", nf=0), ["empty mesh (no faces)"]),
        (ply_ascii("", "", nv=0, nf=0), ["empty mesh"]),
        (ply_ascii(GOOD_V, "2 0 1\n"), [":13: element 'face' row 0", "face has 2 vertices, needs at least 3"]),
        (ply_ascii(GOOD_V, "3 0 1 x\n"), [":13: element 'face' row 0", "malformed input"]),
        (ply_ascii("0 0 0\n1 0\n0 1 0\n", "3 0 1 2\n"), [":11: element 'vertex' row 1", "early end-of-line"]),
        (ply_ascii(GOOD_V, ""), ["element 'face' row 0", "early end-of-file"]),
        (ply_ascii("0 0\n1 0\n0 1\n", "3 0 1 2\n", props="property float x\nproperty float y\n"),
         ["element 'vertex' has no property 'z'"]),
        ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
         + GOOD_V, ["no 'face' element"]),
        ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nbogus line\nend_header\n", [":5:", "bad PLY header"]),
        ("solid cube\nfacet normal 0 0 1\n", [":1: not a PLY file"]),
    ],
)
def test_ply_errors_name_file_element_and_line(tmp_path, content, words):
    p = tmp_path / "bad.ply"
    p.write_text(content)
    with pytest.raises(MeshError) as ei:
        load_ply(p)
    msg = str(ei.value)
    assert msg.startswith(str(p)), msg
    for w in words:
        assert w in msg, msg


def test_ply_binary_errors_name_element_and_row(tmp_path):
    p = write_ply(tmp_path / "b.ply", [[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 9]], text=False)
    with pytest.raises(MeshError, match=r"b\.ply: element 'face' row 1: face index 9 out of range"):
        load_ply(p)
    q = write_ply(tmp_path / "c.ply", [[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]] * 4, text=False)
    data = q.read_bytes()
    q.write_bytes(data[:-6])  # truncated
    with pytest.raises(MeshError, match=r"c\.ply: element 'face' row 3"):
        load_ply(q)


def test_bad_ply_through_the_scene_names_the_object(tmp_path):
    (tmp_path / "bad.ply").write_text(ply_ascii(GOOD_V, "3 0 1 7\n"))
    (tmp_path / "s.toml").write_text('[image]\nwidth = 32\nheight = 32\n[camera]\nposition = [0, 0, 3]\n'
                                     'target = [0, 0, 0]\n[[lights]]\n[[objects]]\nshape = "quad"\n'
                                     '[[objects]]\nmesh = "bad.ply"\n')
    with pytest.raises(SceneError) as ei:
        load_scene(tmp_path / "s.toml")
    msg = str(ei.value)
    assert "s.toml:11: objects[1].mesh:" in msg and "bad.ply:13: element 'face' row 0" in msg, msg


# ---------------------------------------------------------------------------
# orthographic projection


def test_orthographic_maps_points_to_expected_pixels(tmp_path):
    W, H, oh = 320, 200, 4.0
    cam = Camera(position=(1.0, 2.0, 10.0), target=(1.0, 2.0, 0.0), near=1.0, far=30.0,
                 projection="orthographic", ortho_height=oh)
    (tmp_path / "t.obj").write_text("v 1 2 0\nv 2 2 -5\nv 1 3 3\nf 1 2 3\n")
    sc = Scene("t", None, W, H, cam, (0, 0, 0), [Light()], [Object(mesh=str(tmp_path / "t.obj"))])
    sp = screen_primitives(sc)
    px = H / oh  # pixels per world unit, the same in x and y
    expected = [[W / 2, H / 2], [W / 2 + 1 * px, H / 2], [W / 2, H / 2 - 1 * px]]
    # depth (-5 or +3 from the target plane) does not move a point
    np.testing.assert_allclose(np.stack([sp.x, sp.y], axis=1), expected, atol=1e-9)
    # the matrix: x, y scaled by 2/width and 2/height of the view, depth -near..-far -> -1..1
    P = orthographic(oh, W / H, 1.0, 30.0)
    for ez, nz in ((-1.0, -1.0), (-30.0, 1.0)):
        np.testing.assert_allclose((P @ [0, 0, ez, 1.0])[2], nz)
    np.testing.assert_allclose((P @ [oh / 2 * W / H, oh / 2, -5, 1.0])[[0, 1, 3]], [1, 1, 1])


def test_orthographic_scene_keys(tmp_path):
    p = tmp_path / "o.toml"
    p.write_text('[image]\nwidth = 64\nheight = 32\n[camera]\nprojection = "orthographic"\northo_height = 3\n'
                 'position = [0, 0, 5]\ntarget = [0, 0, 0]\n[[lights]]\n[[objects]]\nshape = "quad"\n'
                 'shape_args = { size = 3.0 }\n')
    s = load_scene(p)
    assert s.camera.projection == "orthographic" and s.camera.ortho_height == 3.0
    sp = screen_primitives(s)
    # the 3-unit quad exactly fills the view's height: 32 pixels
    np.testing.assert_allclose([sp.y.min(), sp.y.max()], [0.0, 32.0], atol=1e-9)
    np.testing.assert_allclose([sp.x.min(), sp.x.max()], [16.0, 48.0], atol=1e-9)


# ---------------------------------------------------------------------------
# line numbers in messages

LINED = """description = "lines"
[image]
width = 64
height = 48
[camera]
position = [0, 0, 4]
target = [0, 0, 0]
[[lights]]
direction = [0, 0, -1]
[[materials]]
name = "m"
[[objects]]
shape = "quad"
material = "m"
[[objects]]
shape = "sphere"
shape_args = { segments = 12, rings = 6 }
shading = "gouraud"
"""


@pytest.mark.parametrize(
    "old,new,expected",
    [
        ('shading = "gouraud"', 'shading = "toon"', "s.toml:18: objects[1].shading: expected one of"),
        ("rings = 6 }", "rings = 1 }", "s.toml:17: objects[1].shape_args.rings: expected an integer >= 2"),
        ("height = 48", "height = 0", "s.toml:4: image.height: expected a positive integer"),
        ("height = 48", "height = 48\ndepth = 3", "s.toml:5: image.depth: unknown key"),
        ('name = "m"', 'name = "m"\nshininess = 0', "s.toml:12: materials[0].shininess: expected a number >= 1"),
        ('material = "m"', 'material = "gold"', "s.toml:14: objects[0].material: unknown material 'gold'"),
        ("direction = [0, 0, -1]", "direction = [0, 0, 0]", "s.toml:9: lights[0].direction: expected a non-zero"),
        ("target = [0, 0, 0]", 'target = [0, 0, 0]\nprojection = "orthographic"',
         "s.toml:5: camera.ortho_height: an orthographic camera needs ortho_height"),
        ("target = [0, 0, 0]", 'target = [0, 0, 0]\nprojection = "orthographic"\northo_height = -2',
         "s.toml:9: camera.ortho_height: expected a positive number"),
        ("target = [0, 0, 0]", 'target = [0, 0, 0]\northo_height = 2',
         's.toml:8: camera.ortho_height: only for projection = "orthographic"'),
        ("target = [0, 0, 0]", 'target = [0, 0, 0]\nfov_deg = 30\nprojection = "orthographic"\northo_height = 2',
         "s.toml:8: camera.fov_deg: an orthographic camera has ortho_height"),
        ("target = [0, 0, 0]", 'target = [0, 0, 0]\nprojection = "fisheye"',
         "s.toml:8: camera.projection: expected one of 'perspective', 'orthographic'"),
        ('shading = "gouraud"', 'shading = "gouraud"\ncrease_deg = 200',
         "s.toml:19: objects[1].crease_deg: expected a number of degrees from 0 to 180"),
        ('shading = "gouraud"', 'shading = "gouraud"\nnormals = "file"\ncrease_deg = 30',
         "s.toml:20: objects[1].crease_deg: applies to computed normals"),
        ('shading = "gouraud"', 'shading = "gouraud"\ncrease_deg = "sharp"',
         "s.toml:19: objects[1].crease_deg: expected a number"),
        ('[[objects]]\nshape = "sphere"', '[[objects]]\nshape = "sphere"\nmesh = "x.obj"',
         "s.toml:17: objects[1].mesh: expected exactly one"),
        ("[camera]\nposition = [0, 0, 4]\n", "[camera]\n", "s.toml:5: camera.position: missing required key"),
        ("width = 64", "width = = 64", "s.toml:3: TOML syntax error"),
    ],
)
def test_scene_errors_carry_the_line(tmp_path, old, new, expected):
    assert LINED.count(old) == 1
    p = tmp_path / "s.toml"
    p.write_text(LINED.replace(old, new))
    with pytest.raises(SceneError) as ei:
        load_scene(p)
    assert expected in str(ei.value), str(ei.value)


def test_line_numbers_skip_strings_comments_and_multiline_values(tmp_path):
    text = LINED.replace('description = "lines"', 'description = """two\n[objects]\nlines"""\n# x = [\n'
                                                  'junk = [\n  1,\n  2,\n]')
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(SceneError) as ei:
        load_scene(p)
    assert "s.toml:5: junk: unknown key" in str(ei.value), str(ei.value)
    p.write_text(text.replace("junk = [\n  1,\n  2,\n]", "").replace('shading = "gouraud"', 'shading = "x"'))
    with pytest.raises(SceneError) as ei:
        load_scene(p)
    assert "s.toml:22: objects[1].shading" in str(ei.value), str(ei.value)  # 3 + 1 + 1 lines above [image]


# ---------------------------------------------------------------------------
# near-plane clipping

NEAR = 0.5
# a triangle in the plane y = -0.5 reaching from 3 units ahead to 1 unit behind the eye
CROSSING = np.array([[-1.0, -0.5, -3.0], [0.0, -0.5, 1.0], [1.0, -0.5, -3.0]])


def crossing_scene(tmp_path, keep=False, shading="gouraud", light=None):
    text = "".join(f"v {x} {y} {z}\n" for x, y, z in CROSSING) + "f 1 2 3\n"
    (tmp_path / "c.obj").write_text(text)
    cam = Camera(position=(0.0, 0.0, 0.0), target=(0.0, 0.0, -1.0), near=NEAR, far=50.0, fov_deg=90.0)
    lights = [light or Light(type="point", position=(0.3, 1.0, -1.0))]
    mat = Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.9, 0.6, 0.3), specular=(0.5, 0.5, 0.5), shininess=8)
    return Scene("c", None, 200, 200, cam, (0.2, 0.2, 0.2), lights,
                 [Object(mesh=str(tmp_path / "c.obj"), keep_polygons=keep, shading=shading, material=mat)])


def screen_of(points, W=200, H=200):
    c = np.hstack([points, np.ones((len(points), 1))]) @ perspective(90.0, W / H, NEAR, 50.0).T
    x, y, _ = viewport(c[:, :3] / c[:, 3:], W, H)
    return np.stack([x, y], axis=1)


def shoelace(p):
    return 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])


def test_clip_polygon_near_keeps_the_part_beyond():
    a, t = clip_polygon_near(CROSSING, NEAR)
    v = (1 - t)[:, None] * CROSSING[a] + t[:, None] * CROSSING[(a + 1) % 3]
    np.testing.assert_allclose(v, [[-1, -0.5, -3], [-0.375, -0.5, -0.5], [0.375, -0.5, -0.5], [1, -0.5, -3]])
    assert np.all(v[:, 2] <= -NEAR + 1e-12)
    a, t = clip_polygon_near(CROSSING + [0, 0, 10], NEAR)  # all in front: nothing left
    assert a.size == 0
    a, t = clip_polygon_near(CROSSING - [0, 0, 10], NEAR)  # all beyond: unchanged
    assert a.tolist() == [0, 1, 2] and np.all(t == 0)


@pytest.mark.parametrize("keep", [False, True])
def test_crossing_triangle_is_clipped_not_dropped(tmp_path, keep):
    sc = crossing_scene(tmp_path, keep=keep)
    sp = screen_primitives(sc)
    st = sp.stats
    assert st["clipped_near"] == 1 and st["culled_near"] == 0 and st["culled_outside"] == 0
    assert st["prims_out"] == (1 if keep else 2) and st["clip_extra"] == (0 if keep else 1)
    assert st["faces_in"] + st["clip_extra"] == (st["culled_near"] + st["culled_backface"] + st["culled_outside"]
                                                + st["prims_out"])
    assert np.diff(sp.prim_offsets).tolist() == ([4] if keep else [3, 3])
    # every vertex lies on or beyond the near plane: window depth >= 0, the new ones exactly 0
    assert np.all(sp.z >= 0) and np.sum(sp.z == 0) == (2 if keep else 3)
    # the screen area equals that of the clipped polygon projected
    clipped = np.array([[-1, -0.5, -3], [-0.375, -0.5, -0.5], [0.375, -0.5, -0.5], [1, -0.5, -3]])
    expected = abs(shoelace(screen_of(clipped)))
    got = sum(abs(shoelace(np.stack([sp.x[a:b], sp.y[a:b]], 1)))
              for a, b in zip(sp.prim_offsets[:-1], sp.prim_offsets[1:]))
    assert got == pytest.approx(expected, rel=1e-12)
    # the new vertices sit where the triangle's edges meet the plane
    new = np.stack([sp.x, sp.y], 1)[sp.z == 0]
    np.testing.assert_allclose(np.unique(new.round(9), axis=0), screen_of(clipped[1:3]).round(9), atol=1e-9)


def test_clipped_vertices_interpolate_colour_normal_and_light_vectors(tmp_path):
    sc = crossing_scene(tmp_path)
    sp = screen_primitives(sc)
    V = look_at(sc.camera.position, sc.camera.target, sc.camera.up)
    ends = CROSSING[[0, 1]]  # the left edge: (-1, -0.5, -3) -> (0, -0.5, 1), cut at t = 0.625
    n = np.array([[0.0, 1.0, 0.0]] * 2)
    col = shade_vertices(n, ends, sc.objects[0].material, sc.lights, sc.ambient_light, view=V)
    t = 2.5 / 4.0
    expect = (1 - t) * col[0] + t * col[1]
    at = np.nonzero((sp.z == 0) & (sp.x < 100))[0]
    assert at.size >= 1
    for i in at:
        np.testing.assert_allclose(sp.color[i], expect, rtol=1e-12)
        np.testing.assert_allclose(sp.normal[i], [0, 1, 0], atol=1e-12)
        # L: the interpolated unit vectors toward the point light, normalised again
        q = np.array([0.3, 1.0, -1.0])
        l0, l1 = (q - ends[0]) / np.linalg.norm(q - ends[0]), (q - ends[1]) / np.linalg.norm(q - ends[1])
        li = (1 - t) * l0 + t * l1
        np.testing.assert_allclose(sp.vlight[i, 0], li / np.linalg.norm(li), rtol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(sp.vhalf[i, 0]), 1.0)
    # both pieces of the clipped triangle share one flat colour
    f = screen_primitives(crossing_scene(tmp_path, shading="flat"))
    np.testing.assert_array_equal(f.flat_color[0], f.flat_color[1])


def test_entirely_in_front_is_still_culled(tmp_path):
    sc = crossing_scene(tmp_path)
    sc.objects[0].translate = (0.0, 0.0, 3.6)  # every vertex in front of the near plane now
    st = screen_primitives(sc).stats
    assert st["culled_near"] == 1 and st["clipped_near"] == 0 and st["prims_out"] == 0


def test_clipped_floor_renders_like_the_reference(tmp_path):
    # a floor grid running under the camera: many triangles cross the near plane
    p = tmp_path / "floor.toml"
    p.write_text('[image]\nwidth = 160\nheight = 120\n[camera]\nposition = [0, 0.6, 2.0]\ntarget = [0, 0.2, 0]\n'
                 'fov_deg = 70\nnear = 0.3\nfar = 20\n[[lights]]\ndirection = [0.3, -1, -0.4]\n[[objects]]\n'
                 'mesh = "floor.obj"\nshading = "gouraud"\n')
    g = quad_grid(12, 12, 6.0)
    rot = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)  # z = 0 plane turned to face +y
    g = Mesh(g.positions @ rot.T, g.face_offsets, g.face_indices)
    (tmp_path / "floor.obj").write_text(obj_text(g))
    f = render(load_scene(p))
    assert f.geometry_stats["clipped_near"] > 0
    e = metrics.shading_error(f.model_rgb, f.model_id, f.ref_rgb, f.ref_id, 8)
    assert e["coverage_mismatch_pixels"] == 0 and e["max_abs_lsb"] <= 1
    # the floor reaches the bottom of the frame: the clipped part is drawn
    assert np.all(f.model_id[-1] >= 0)


# ---------------------------------------------------------------------------
# docs/scenes.md


def docs_example() -> str:
    blocks = re.findall(r"```toml\n(.*?)```", DOCS.read_text(encoding="utf-8"), re.S)
    ex = [b for b in blocks if b.startswith("# example.toml")]
    assert len(ex) == 1
    return ex[0]


def test_docs_example_loads_and_renders(tmp_path):
    p = tmp_path / "example.toml"
    p.write_text(docs_example())
    s = load_scene(p)
    assert len(s.objects) >= 3 and len(s.lights) == 2
    r = subprocess.run([sys.executable, "-m", "pyharness", "render", str(p), "--width", "320", "--height", "200",
                        "--out", str(tmp_path / "out")], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["coverage_mismatch_pixels"] == 0 and m["pixels_covered"] > 10000


def test_docs_cover_every_key():
    from pyharness import scene as sc

    text = DOCS.read_text(encoding="utf-8")
    keys = set(sc._TOP_KEYS + sc._IMAGE_KEYS + sc._CAMERA_KEYS + sc._AMBIENT_KEYS + sc._LIGHT_KEYS
               + sc._MATERIAL_KEYS + sc._OBJECT_KEYS)
    for shape, args in sc.SHAPES.items():
        keys |= {shape, *args}
    missing = sorted(k for k in keys if not any(f"`{w}`" in text for w in (k, f"[{k}]", f"[[{k}]]")))
    assert not missing, missing


# ---------------------------------------------------------------------------
# the newer built-in scenes

NEW_SCENES = ["spot", "fandisk", "suzanne", "sphere_grid", "mach_bands", "rotated_quad", "overlap"]


@pytest.mark.parametrize("name", NEW_SCENES)
def test_new_scene_builds_inside_the_frame(name):
    s = load_scene(name)
    assert s.description
    sp = screen_primitives(s)
    st = sp.stats
    assert st["prims_out"] > 0 and st["culled_outside"] == 0 and st["culled_near"] == 0
    assert st["clipped_near"] == 0
    assert np.all((sp.x >= 0) & (sp.x <= s.width) & (sp.y >= 0) & (sp.y <= s.height))


@pytest.mark.parametrize("name", NEW_SCENES)
def test_new_scene_renders_within_2_lsb(name):
    f = render(name)
    e = shading_error_of(f)
    assert e["coverage_mismatch_pixels"] == 0
    assert e["pixels_covered"] > 0.1 * f.scene.width * f.scene.height
    if name == "sphere_grid":
        # the spheres past n = 44 exceed 2 LSB at the default design (the power unit's limit): the
        # bound holds on the first seven, and the error grows with the exponent (checked below)
        per = sphere_grid_errors(f)
        assert max(per[:7]) <= 2, per
        assert per[-1] > per[7] and max(per) == e["max_abs_lsb"]
    else:
        assert e["max_abs_lsb"] <= 2, e["max_abs_lsb"]


def sphere_grid_errors(f) -> list[int]:
    err = metrics.error_lsb_map(f.model_rgb, f.model_id, f.ref_rgb, f.ref_id, 8)
    H, W = f.model_id.shape
    scale = H / f.scene.camera.ortho_height  # pixels per world unit
    out = []
    for obj in f.scene.objects:
        x, y, _ = obj.translate
        cx, cy, r = W / 2 + x * scale, H / 2 - y * scale, 1.1 * scale
        box = err[int(cy - r):int(cy + r), int(cx - r):int(cx + r)]
        out.append(int(np.nanmax(box)))
    return out


def test_sphere_grid_spread_and_fandisk_creases():
    s = load_scene("sphere_grid")
    shin = [o.material.shininess for o in s.objects]
    assert len(shin) == 12 and shin[0] == 1 and shin[-1] == 1024 and shin == sorted(shin)
    assert s.camera.projection == "orthographic"
    f = load_scene("fandisk")
    assert f.objects[0].crease_deg == 30
    sp = screen_primitives(f)
    assert sp.stats["sharp_edges"] > 500


def test_overlap_painters_order_agrees_with_the_depth_unit():
    a = render("overlap", {"depth_test": "off"})
    b = render("overlap", {"depth_test": "on"})
    auto = render("overlap")  # the objects overlap: the default design builds the depth unit
    assert np.array_equal(auto.model_rgb, b.model_rgb) and np.array_equal(auto.model_id, b.model_id)
    covered = a.model_id >= 0
    assert np.array_equal(covered, b.model_id >= 0)
    # three objects overlap on screen: each is partly hidden, and the painter's order hides the same
    # pixels as the z-buffer but for a handful where the teapot overlaps itself
    differ = a.model_id != b.model_id
    assert differ.sum() < 1e-3 * covered.sum()
    # each object (one material each) keeps a good part of the frame
    mat = a.stream.prim_material[a.model_id[covered]]
    assert np.bincount(mat, minlength=3).min() > 5000
    e = shading_error_of(b)
    assert e["coverage_mismatch_pixels"] == 0 and e["max_abs_lsb"] <= 2


def test_rotated_quad_orientation_dependence():
    s = load_scene("rotated_quad")
    angles = sorted({o.rotate_deg[2] for o in s.objects})
    assert angles == [0, 15, 30, 45, 60, 75]
    f = render(s)
    sizes = np.diff(f.stream.prim_offsets)
    assert set(sizes.tolist()) == {3, 4}  # kept quads above, host triangles below
    # every copy shares its corner colours (a headlight), but the kept quads' pictures differ
    # from a turned copy of the unturned one, the triangles' much less
    rgb = f.model_rgb.astype(float)
    H, W = f.model_id.shape
    scale = H / s.camera.ortho_height

    def patch(obj, ang=0.0):
        x, y, _ = obj.translate
        cx, cy = W / 2 + x * scale, H / 2 - y * scale
        rr = np.linspace(-0.45, 0.45, 15) * scale
        u, v = np.meshgrid(rr, rr)
        c, sn = math.cos(math.radians(ang)), math.sin(math.radians(ang))
        px, py = cx + c * u - sn * v, cy - (sn * u + c * v)
        return rgb[py.astype(int), px.astype(int)]

    def diff(row):
        objs = [o for o in s.objects if o.keep_polygons == (row == 0)]
        ref = patch(objs[0])
        return max(np.abs(patch(o, o.rotate_deg[2]) - ref).mean() for o in objs[1:])

    assert diff(0) > 2 * diff(1)


# ---------------------------------------------------------------------------
# the shapes in scene files

SHAPE_SCENE = """[image]
width = 96
height = 96
[camera]
position = [0, 1.5, 5]
target = [0, 0, 0]
[[lights]]
direction = [-0.3, -0.6, -1]
[[objects]]
shape = "{shape}"
shape_args = {{ {args} }}
normals = "{normals}"
"""


@pytest.mark.parametrize("shape,args,generator", [
    ("icosphere", "subdivisions = 3, radius = 1.2", lambda: icosphere(3, 1.2)),
    ("torus", "major = 1.2, minor = 0.4, segments = 24, rings = 12", lambda: torus(1.2, 0.4, 24, 12)),
    ("cylinder", "segments = 10, radius = 0.8, height = 1.5, caps = false", lambda: cylinder(10, 0.8, 1.5, False)),
    ("cube", "size = 1.5", lambda: cube(1.5)),
    ("quad_grid", "nx = 3, ny = 2, size = 2.0, jitter = 0.3, seed = 5", lambda: quad_grid(3, 2, 2.0, 0.3, 5)),
])
def test_shapes_in_scene_files(tmp_path, shape, args, generator):
    from pyharness.scene import object_mesh

    p = tmp_path / "s.toml"
    p.write_text(SHAPE_SCENE.format(shape=shape, args=args, normals="file"))
    s = load_scene(p)
    m, g = object_mesh(s.objects[0]), generator()
    np.testing.assert_array_equal(m.positions, g.positions)
    np.testing.assert_array_equal(m.face_indices, g.face_indices)
    np.testing.assert_array_equal(m.normals, g.normals)
    f = render(s)
    e = metrics.shading_error(f.model_rgb, f.model_id, f.ref_rgb, f.ref_id, 8)
    assert e["pixels_covered"] > 500 and e["coverage_mismatch_pixels"] == 0 and e["max_abs_lsb"] <= 1
    # the defaults alone are a valid shape too
    p.write_text(SHAPE_SCENE.format(shape=shape, args="", normals="area"))
    assert screen_primitives(load_scene(p)).stats["prims_out"] > 0


@pytest.mark.parametrize("shape,args,key,fragment", [
    ("icosphere", "subdivisions = 8", "shape_args.subdivisions", "expected an integer from 0 to 7, got 8"),
    ("icosphere", "subdivisions = 1.5", "shape_args.subdivisions", "expected an integer"),
    ("torus", "major = 1, minor = 1", "shape_args.minor", "expected a number smaller than major (1"),
    ("torus", "rings = 2", "shape_args.rings", "expected an integer >= 3, got 2"),
    ("cylinder", "caps = 1", "shape_args.caps", "expected true or false, got integer 1"),
    ("cylinder", "height = 0", "shape_args.height", "expected a positive number"),
    ("cube", "size = -2", "shape_args.size", "expected a positive number"),
    ("cube", "sides = 6", "shape_args.sides", "unknown key (allowed keys: size)"),
    ("quad_grid", "jitter = 0.5", "shape_args.jitter", "expected a number from 0 to 0.45, got 0.5"),
    ("quad_grid", "seed = -1", "shape_args.seed", "expected an integer >= 0, got -1"),
    ("quad_grid", "nx = 0", "shape_args.nx", "expected an integer >= 1, got 0"),
    ("quad_grid", "tilt_deg = 90", "shape_args.tilt_deg", "expected a number between -90 and 90, got 90"),
])
def test_shape_argument_errors(tmp_path, shape, args, key, fragment):
    p = tmp_path / "s.toml"
    p.write_text(SHAPE_SCENE.format(shape=shape, args=args, normals="area"))
    with pytest.raises(SceneError) as ei:
        load_scene(p)
    assert f"s.toml:11: objects[0].{key}: {fragment}" in str(ei.value), str(ei.value)
