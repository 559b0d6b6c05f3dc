"""Tests for pyharness.mesh: OBJ parsing, errors, normals, procedural shapes."""

import math
import time
from pathlib import Path

import numpy as np
import pytest

from pyharness.mesh import (
    Mesh,
    MeshError,
    face_normals,
    load_obj,
    quad,
    uv_sphere,
    vertex_normals,
)

TEAPOT = Path(__file__).resolve().parent.parent / "pyharness" / "data" / "meshes" / "teapot.obj"


def write(tmp_path, text, name="m.obj"):
    p = tmp_path / name
    p.write_text(text)
    return p


def faces_of(m: Mesh):
    return [m.face_indices[m.face_offsets[f]:m.face_offsets[f + 1]].tolist() for f in range(m.face_count)]


# ---------------------------------------------------------------------------
# parsing


def test_parse_quads_negative_indices_and_slash_forms(tmp_path):
    p = write(
        tmp_path,
        """# a comment
mtllib foo.mtl
o thing
g group
s 1
usemtl red
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0   # trailing comment
vt 0 0
vt 1 0
vt 1 1
vn 0 0 1
f 1 2 3 4
f 1/1 2/2 3/3
f 1/1/1 3/3/1 4/1/1
f 2//1 3//1 4//1
f -4 -3 -2 -1
v 2 0 0
f -1 2 3
""",
    )
    m = load_obj(p)
    assert m.name == "m"
    assert m.positions.dtype == np.float64 and m.positions.shape == (5, 3)
    assert m.face_offsets.dtype == np.int64 and m.face_indices.dtype == np.int64
    assert m.face_offsets.tolist() == [0, 4, 7, 10, 13, 17, 20]
    assert faces_of(m) == [[0, 1, 2, 3], [0, 1, 2], [0, 2, 3], [1, 2, 3], [0, 1, 2, 3], [4, 1, 2]]
    assert m.face_count == 6
    assert not m.is_triangles
    # not every face vertex references a normal -> no per-position normals
    assert m.normals is None


def test_vertex_w_and_colours_accepted(tmp_path):
    m = load_obj(write(tmp_path, "v 1 2 3 1.0\nv 4 5 6 0.1 0.2 0.3\nv 7 8 9\nf 1 2 3\n"))
    np.testing.assert_array_equal(m.positions, [[1, 2, 3], [4, 5, 6], [7, 8, 9]])


def test_file_normals_mapped_to_positions(tmp_path):
    p = write(
        tmp_path,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
        "vn 0 0 1\nvn 0 0 1\nvn 1 0 0\n"
        "f 1//1 2//2 3//3\nf 1//2 3//3 4//1\n",
    )
    m = load_obj(p)
    assert m.normals is not None
    np.testing.assert_array_equal(m.normals, [[0, 0, 1], [0, 0, 1], [1, 0, 0], [0, 0, 1]])


def test_inconsistent_file_normals_dropped(tmp_path):
    p = write(
        tmp_path,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nvn 1 0 0\n"
        "f 1//1 2//1 3//1\nf 1//2 3//1 4//1\n",
    )
    assert load_obj(p).normals is None


def test_triangulated_fan():
    m = Mesh(
        positions=np.array([[0, 0, 0], [1, 0, 0], [2, 1, 0], [1, 2, 0], [0, 1, 0], [5, 5, 5], [6, 5, 5], [5, 6, 5]], float),
        face_offsets=np.array([0, 5, 8]),
        face_indices=np.array([0, 1, 2, 3, 4, 5, 6, 7]),
        name="pent",
    )
    t = m.triangulated()
    assert t.is_triangles and t.face_count == 4
    assert faces_of(t) == [[0, 1, 2], [0, 2, 3], [0, 3, 4], [5, 6, 7]]
    assert t.name == "pent"
    assert m.face_count == 2  # original untouched
    # fan triangulation of a planar polygon keeps its normal
    np.testing.assert_allclose(face_normals(t), [[0, 0, 1]] * 4, atol=1e-12)


# ---------------------------------------------------------------------------
# errors: each names the file and the line


BAD_CASES = [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9999\n", 4, "9999"),  # out of range
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 0 1 2\n", 5, "index 0"),  # index 0
    ("v 0 0 0\nv 1 0 0\nf -3 1 2\n", 3, "index -3"),  # negative out of range
    ("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", 2, "finite"),  # NaN
    ("v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n", 3, "finite"),  # Inf
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", 4, "at least 3"),  # too few vertices
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", 3, "no faces"),  # empty mesh
    ("v 0 0 0\nv 1 0x 0\nv 0 1 0\nf 1 2 3\n", 2, "'0x'"),  # bad number in v
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 three\n", 4, "three"),  # bad number in f
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2/x 3\n", 4, "2/x"),  # bad texture index
    ("v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", 1, "3 numbers"),  # short vertex
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//5\n", 5, "normal index 5"),
]


@pytest.mark.parametrize("text,line,fragment", BAD_CASES)
def test_errors_name_file_and_line(tmp_path, text, line, fragment):
    p = write(tmp_path, text, name="broken.obj")
    with pytest.raises(MeshError) as ei:
        load_obj(p)
    msg = str(ei.value)
    assert f"broken.obj:{line}:" in msg, msg
    assert fragment in msg
    assert isinstance(ei.value, ValueError)


def test_out_of_range_message_counts_vertices(tmp_path):
    p = write(tmp_path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 7\n", name="teapot.obj")
    with pytest.raises(MeshError, match=r"teapot\.obj:5: face index 7 out of range \(mesh has 3 vertices\)"):
        load_obj(p)


def test_unreadable_file(tmp_path):
    with pytest.raises(MeshError, match="missing.obj"):
        load_obj(tmp_path / "missing.obj")
    with pytest.raises(MeshError, match="adir"):
        (tmp_path / "adir").mkdir()
        load_obj(tmp_path / "adir")


# ---------------------------------------------------------------------------
# normals


def test_face_normals_newell_and_degenerate():
    m = Mesh(
        positions=np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0], [0, 0, 0], [1, 0, 0], [3, 0, 0]], float),
        face_offsets=np.array([0, 4, 7]),
        face_indices=np.array([0, 1, 2, 3, 4, 5, 6]),
    )
    fn = face_normals(m)
    np.testing.assert_allclose(fn[0], [0, 0, 1])
    assert np.all(np.isfinite(fn))
    np.testing.assert_allclose(np.linalg.norm(fn, axis=1), 1.0)
    # clockwise polygon gives -z
    m2 = Mesh(m.positions, np.array([0, 4]), np.array([3, 2, 1, 0]))
    np.testing.assert_allclose(face_normals(m2)[0], [0, 0, -1])


def test_sphere_normals_match_analytic():
    s = uv_sphere(24, 12)
    for mode, tol in (("angle", 1.2e-2), ("average", 1e-3)):
        vn = vertex_normals(s, mode)
        assert np.abs(vn - s.normals).max() < tol, mode
    s = uv_sphere(48, 24)
    vn = vertex_normals(s, "area")
    cos = np.einsum("ij,ij->i", vn, s.normals)
    assert cos.min() > 0.999  # outward everywhere
    assert np.median(np.abs(vn - s.normals).max(axis=1)) < 1e-2
    np.testing.assert_allclose(np.linalg.norm(vn, axis=1), 1.0)


def cube_split():
    """A unit cube as 6 quads with 4 vertices each (24 vertices): every corner triplicated."""
    quads = [
        [(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)],  # +z
        [(1, 0, 0), (0, 0, 0), (0, 1, 0), (1, 1, 0)],  # -z
        [(1, 0, 1), (1, 0, 0), (1, 1, 0), (1, 1, 1)],  # +x
        [(0, 0, 0), (0, 0, 1), (0, 1, 1), (0, 1, 0)],  # -x
        [(0, 1, 1), (1, 1, 1), (1, 1, 0), (0, 1, 0)],  # +y
        [(0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1)],  # -y
    ]
    pos = np.array([v for q in quads for v in q], dtype=float) - 0.5
    return Mesh(pos, np.arange(0, 25, 4), np.arange(24), name="cube")


def test_cube_faces_point_outward():
    c = cube_split()
    fn = face_normals(c)
    centres = np.array([c.positions[4 * f:4 * f + 4].mean(axis=0) for f in range(6)])
    np.testing.assert_allclose(fn, centres * 2, atol=1e-12)


@pytest.mark.parametrize("mode", ["area", "angle", "average"])
def test_welding_duplicated_positions(mode):
    c = cube_split()
    vn = vertex_normals(c, mode)
    expected = np.sign(c.positions) / math.sqrt(3.0)
    np.testing.assert_allclose(vn, expected, atol=1e-12)
    # the three copies of a corner agree (seams would show otherwise)
    same = np.all(c.positions == c.positions[0], axis=1)
    assert same.sum() == 3
    assert np.ptp(vn[same], axis=0).max() == 0.0


def test_welding_treats_negative_zero_as_zero():
    pos = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [-0.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    # two triangles meeting at the origin (written once as 0.0, once as -0.0)
    m = Mesh(pos, np.array([0, 3, 6]), np.array([0, 1, 2, 3, 5, 4]))
    vn = vertex_normals(m)
    np.testing.assert_allclose(vn[0], vn[3])


def hinge():
    """Vertex 0 is shared by a big face (normal +z, 90 deg at 0) and a small one (normal +x, 45 deg at 0)."""
    pos = np.array([[0, 0, 0], [10, 0, 0], [0, 10, 0], [0, 1, 0], [0, 1, 1]], dtype=float)
    return Mesh(pos, np.array([0, 3, 6]), np.array([0, 1, 2, 0, 3, 4]))


def test_normal_modes_differ():
    m = hinge()
    fn = face_normals(m)
    np.testing.assert_allclose(fn, [[0, 0, 1], [1, 0, 0]], atol=1e-12)
    area = vertex_normals(m, "area")[0]
    angle = vertex_normals(m, "angle")[0]
    avg = vertex_normals(m, "average")[0]
    np.testing.assert_allclose(area, np.array([1, 0, 100]) / math.sqrt(10001), atol=1e-12)
    np.testing.assert_allclose(angle, np.array([1, 0, 2]) / math.sqrt(5), atol=1e-12)
    np.testing.assert_allclose(avg, np.array([1, 0, 1]) / math.sqrt(2), atol=1e-12)
    # a vertex of only one face gets that face's normal in every mode
    for mode in ("area", "angle", "average"):
        np.testing.assert_allclose(vertex_normals(m, mode)[1], [0, 0, 1], atol=1e-12)


def test_bad_mode():
    with pytest.raises(ValueError, match="unknown normal mode"):
        vertex_normals(hinge(), "sideways")


def test_zero_sum_normals_fall_back_and_never_nan():
    # the same triangle twice with opposite windings: sums cancel exactly
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5], [7, 7, 7], [8, 8, 8], [9, 9, 9]], dtype=float)
    # face 2 is degenerate (collinear), vertex 6 is not used by any face
    m = Mesh(pos, np.array([0, 3, 6, 9]), np.array([0, 1, 2, 0, 2, 1, 3, 4, 5]))
    for mode in ("area", "angle", "average"):
        vn = vertex_normals(m, mode)
        assert np.all(np.isfinite(vn)), mode
        np.testing.assert_allclose(np.linalg.norm(vn, axis=1), 1.0)
        # adjacent face normal (either winding)
        assert abs(vn[0][2]) == pytest.approx(1.0)
        np.testing.assert_allclose(vn[3:], [[0, 0, 1]] * 4)


# ---------------------------------------------------------------------------
# shapes


def test_uv_sphere_topology_and_normals():
    s = uv_sphere(24, 12, radius=2.0)
    assert s.vertex_count == 24 * 11 + 2
    assert s.face_count == 24 * 10 + 2 * 24
    assert np.bincount(s.face_sizes).tolist()[3:] == [48, 240]
    np.testing.assert_allclose(np.linalg.norm(s.positions, axis=1), 2.0)
    np.testing.assert_allclose(s.normals, s.positions / 2.0)
    fn = face_normals(s)
    centres = np.array([s.positions[s.face_indices[a:b]].mean(axis=0) for a, b in zip(s.face_offsets[:-1], s.face_offsets[1:])])
    assert np.all(np.einsum("ij,ij->i", fn, centres) > 0)  # counter-clockwise from outside
    assert s.triangulated().face_count == 24 * 10 * 2 + 48
    with pytest.raises(ValueError):
        uv_sphere(2, 12)


def test_quad_shape():
    q = quad(3.0)
    assert q.face_count == 1 and q.face_sizes.tolist() == [4]
    np.testing.assert_allclose(q.positions[:, 2], 0)
    np.testing.assert_allclose(np.ptp(q.positions[:, :2], axis=0), [3, 3])
    np.testing.assert_allclose(face_normals(q), [[0, 0, 1]])
    np.testing.assert_allclose(q.normals, [[0, 0, 1]] * 4)
    t = quad(2.0, tilt_deg=30.0)
    np.testing.assert_allclose(t.normals[:, 0], np.sign(t.positions[:, 0]) * 0.5)
    np.testing.assert_allclose(np.linalg.norm(t.normals, axis=1), 1.0)


# ---------------------------------------------------------------------------
# shipped mesh and speed


def test_shipped_teapot():
    m = load_obj(TEAPOT)
    assert m.vertex_count == 3644 and m.face_count == 6320 and m.is_triangles
    assert m.normals is None
    np.testing.assert_allclose(m.positions.min(axis=0), [-3, 0, -2], atol=1e-3)
    np.testing.assert_allclose(m.positions.max(axis=0), [3.434, 3.15, 2], atol=1e-3)
    # the body (away from spout, handle, lid) has outward normals
    vn = vertex_normals(m)
    body = (np.abs(m.positions[:, 0]) < 1.0) & (m.positions[:, 1] > 0.5) & (m.positions[:, 1] < 2.0)
    radial = m.positions[body] * [1, 0, 1]
    assert np.mean(np.einsum("ij,ij->i", vn[body], radial) > 0) > 0.99
    # seams are welded: vertices at equal positions get equal normals
    order = np.lexsort(m.positions.T)
    p, n = m.positions[order], vn[order]
    dup = np.all(p[1:] == p[:-1], axis=1)
    assert dup.sum() > 300
    np.testing.assert_array_equal(n[1:][dup], n[:-1][dup])


def test_load_70k_faces_quickly(tmp_path):
    s = uv_sphere(256, 138).triangulated()
    assert s.face_count > 70000
    lines = ["v %.6f %.6f %.6f" % tuple(p) for p in s.positions]
    lines += ["f %d %d %d" % tuple(t + 1) for t in s.face_indices.reshape(-1, 3)]
    p = write(tmp_path, "\n".join(lines) + "\n", name="big.obj")
    t0 = time.perf_counter()
    m = load_obj(p)
    vertex_normals(m)
    elapsed = time.perf_counter() - t0
    assert m.face_count == s.face_count
    assert elapsed < 3.0, elapsed
