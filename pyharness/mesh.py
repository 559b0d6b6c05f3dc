"""Polygon meshes for the spanfx harness: OBJ loading, normals, procedural shapes.

A :class:`Mesh` keeps polygons as polygons.  Face ``f`` has the vertex indices
``face_indices[face_offsets[f]:face_offsets[f + 1]]`` (0-based, counter-clockwise
seen from the front).  :meth:`Mesh.triangulated` turns it into a triangle mesh
by fan triangulation.

OBJ support (:func:`load_obj`): statements ``v``, ``vn`` and ``f``; face vertices
written ``i``, ``i/t``, ``i/t/n`` or ``i//n``, with 1-based or negative
(relative) indices.  ``vt``, ``o``, ``g``, ``s``, ``usemtl``, ``mtllib``,
comments and any other statement are ignored.  Every problem raises
:class:`MeshError` whose message starts with ``FILE:LINE:``.

Vertex normals (:func:`vertex_normals`) are computed with vertices that share an
identical position welded together, so duplicated seam vertices (the Utah
teapot has many) get one common normal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

__all__ = [
    "MeshError",
    "Mesh",
    "load_obj",
    "face_normals",
    "vertex_normals",
    "NORMAL_MODES",
    "fan_triangulate",
    "polygon_area_vectors",
    "weld_map",
    "uv_sphere",
    "quad",
]

NORMAL_MODES = ("area", "angle", "average")


class MeshError(ValueError):
    """A mesh file could not be loaded; the message names the file and line."""


@dataclass
class Mesh:
    """A polygon mesh.

    positions:    (V, 3) float64
    face_offsets: (F + 1,) int64, face f is face_indices[face_offsets[f]:face_offsets[f+1]]
    face_indices: (sum of face sizes,) int64, 0-based vertex indices
    normals:      (V, 3) float64 per-position normals (from the file or analytic), or None
    name:         a short name (the file stem for loaded meshes)
    """

    positions: np.ndarray
    face_offsets: np.ndarray
    face_indices: np.ndarray
    normals: np.ndarray | None = None
    name: str = "mesh"

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=np.float64).reshape(-1, 3)
        self.face_offsets = np.asarray(self.face_offsets, dtype=np.int64).reshape(-1)
        self.face_indices = np.asarray(self.face_indices, dtype=np.int64).reshape(-1)
        if self.normals is not None:
            self.normals = np.asarray(self.normals, dtype=np.float64).reshape(-1, 3)
            if self.normals.shape != self.positions.shape:
                raise ValueError(
                    f"mesh {self.name!r}: normals shape {self.normals.shape} "
                    f"differs from positions shape {self.positions.shape}"
                )
        if self.face_offsets.size == 0 or self.face_offsets[0] != 0:
            raise ValueError(f"mesh {self.name!r}: face_offsets must start with 0")
        if self.face_offsets[-1] != self.face_indices.size:
            raise ValueError(
                f"mesh {self.name!r}: face_offsets[-1] = {self.face_offsets[-1]} but "
                f"there are {self.face_indices.size} face indices"
            )
        sizes = np.diff(self.face_offsets)
        if sizes.size and sizes.min() < 3:
            raise ValueError(f"mesh {self.name!r}: a face has fewer than 3 vertices")
        if self.face_indices.size and (
            self.face_indices.min() < 0 or self.face_indices.max() >= len(self.positions)
        ):
            raise ValueError(f"mesh {self.name!r}: face index out of range")

    # -- queries ---------------------------------------------------------------
    @property
    def vertex_count(self) -> int:
        return int(self.positions.shape[0])

    @property
    def face_count(self) -> int:
        return int(self.face_offsets.size - 1)

    @property
    def face_sizes(self) -> np.ndarray:
        """(F,) int64 number of vertices of each face."""
        return np.diff(self.face_offsets)

    @property
    def is_triangles(self) -> bool:
        return bool(np.all(self.face_sizes == 3))

    def triangles(self) -> np.ndarray:
        """(F, 3) int64 view of the faces; only for a triangle mesh."""
        if not self.is_triangles:
            raise ValueError(f"mesh {self.name!r} has non-triangular faces; use triangulated()")
        return self.face_indices.reshape(-1, 3)

    def triangulated(self) -> "Mesh":
        """A new mesh with every face fan-triangulated: (v0, vi, vi+1), i = 1..n-2."""
        tri, _ = fan_triangulate(self.face_offsets, self.face_indices)
        normals = None if self.normals is None else self.normals.copy()
        return Mesh(
            positions=self.positions.copy(),
            face_offsets=np.arange(0, 3 * len(tri) + 1, 3, dtype=np.int64),
            face_indices=tri.reshape(-1),
            normals=normals,
            name=self.name,
        )


def fan_triangulate(face_offsets: np.ndarray, face_indices: np.ndarray):
    """Fan-triangulate polygons given by offsets/indices.

    Returns ``(tris (T, 3) int64, face_of_tri (T,) int64)``.
    """
    face_offsets = np.asarray(face_offsets, dtype=np.int64)
    face_indices = np.asarray(face_indices, dtype=np.int64)
    sizes = np.diff(face_offsets)
    ntri = sizes - 2
    face_of_tri = np.repeat(np.arange(sizes.size, dtype=np.int64), ntri)
    first_tri = np.cumsum(ntri) - ntri
    k = np.arange(face_of_tri.size, dtype=np.int64) - first_tri[face_of_tri] + 1
    start = face_offsets[:-1][face_of_tri]
    tris = np.stack(
        [face_indices[start], face_indices[start + k], face_indices[start + k + 1]], axis=1
    )
    return tris, face_of_tri


# ----------------------------------------------------------------------------
# OBJ loading
# ----------------------------------------------------------------------------


def _parse_vec3(parts: list[str], where: str, kind: str) -> tuple[float, float, float]:
    if len(parts) < 4:
        raise MeshError(f"{where}: '{kind}' needs 3 numbers, got {len(parts) - 1}")
    try:
        x, y, z = float(parts[1]), float(parts[2]), float(parts[3])
    except ValueError:
        bad = next(p for p in parts[1:4] if not _is_float(p))
        raise MeshError(f"{where}: bad number {bad!r} in '{kind}' statement") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise MeshError(f"{where}: non-finite coordinate in '{kind}' statement ({x}, {y}, {z})")
    # also validate an optional 4th (w) component of 'v' so typos do not pass silently
    for extra in parts[4:]:
        if not _is_float(extra):
            raise MeshError(f"{where}: bad number {extra!r} in '{kind}' statement")
    return x, y, z


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def load_obj(path: str | PathLike) -> Mesh:
    """Load a Wavefront OBJ file.  Raises :class:`MeshError` (``FILE:LINE: ...``)."""
    path = Path(path)
    fname = str(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MeshError(f"{fname}:0: cannot read file: {exc.strerror or exc}") from None
    text = data.decode("utf-8", errors="replace")

    pos: list[tuple[float, float, float]] = []
    nrm: list[tuple[float, float, float]] = []
    fidx: list[int] = []  # 0-based position index per corner (may be >= V until the end)
    nidx: list[int] = []  # 0-based normal index per corner, -1 when absent
    foff: list[int] = [0]
    fline: list[int] = []
    all_have_normals = True

    lineno = 0
    for lineno, line in enumerate(text.splitlines(), start=1):
        if "#" in line:
            line = line[: line.index("#")]
        parts = line.split()
        if not parts:
            continue
        kw = parts[0]
        if kw == "v":
            pos.append(_parse_vec3(parts, f"{fname}:{lineno}", "v"))
        elif kw == "vn":
            nrm.append(_parse_vec3(parts, f"{fname}:{lineno}", "vn"))
        elif kw == "f":
            n = len(parts) - 1
            if n < 3:
                raise MeshError(f"{fname}:{lineno}: face has {n} vertices, needs at least 3")
            nv = len(pos)
            for tok in parts[1:]:
                if "/" in tok:
                    sub = tok.split("/")
                    if len(sub) > 3:
                        raise MeshError(f"{fname}:{lineno}: bad face vertex {tok!r}")
                    try:
                        i = int(sub[0])
                        if len(sub) >= 2 and sub[1]:
                            int(sub[1])  # texture index: validated, not used
                        ni = int(sub[2]) if len(sub) == 3 and sub[2] else None
                    except ValueError:
                        raise MeshError(f"{fname}:{lineno}: bad number in face vertex {tok!r}") from None
                else:
                    try:
                        i = int(tok)
                    except ValueError:
                        raise MeshError(f"{fname}:{lineno}: bad number in face vertex {tok!r}") from None
                    ni = None
                if i > 0:
                    fidx.append(i - 1)
                elif i < 0:
                    if nv + i < 0:
                        raise MeshError(
                            f"{fname}:{lineno}: face index {i} out of range "
                            f"(only {nv} vertices defined so far)"
                        )
                    fidx.append(nv + i)
                else:
                    raise MeshError(f"{fname}:{lineno}: face index 0 is invalid (OBJ indices start at 1)")
                if ni is None:
                    all_have_normals = False
                    nidx.append(-1)
                else:
                    nn = len(nrm)
                    if ni > 0:
                        if ni > nn:
                            raise MeshError(
                                f"{fname}:{lineno}: normal index {ni} out of range "
                                f"(only {nn} normals defined so far)"
                            )
                        nidx.append(ni - 1)
                    elif ni < 0:
                        if nn + ni < 0:
                            raise MeshError(
                                f"{fname}:{lineno}: normal index {ni} out of range "
                                f"(only {nn} normals defined so far)"
                            )
                        nidx.append(nn + ni)
                    else:
                        raise MeshError(f"{fname}:{lineno}: normal index 0 is invalid (OBJ indices start at 1)")
            foff.append(len(fidx))
            fline.append(lineno)
        # everything else (vt, o, g, s, usemtl, mtllib, l, ...) is ignored

    if len(fline) == 0:
        raise MeshError(f"{fname}:{lineno}: empty mesh (no faces)")

    positions = np.array(pos, dtype=np.float64).reshape(-1, 3)
    face_indices = np.array(fidx, dtype=np.int64)
    face_offsets = np.array(foff, dtype=np.int64)
    V = positions.shape[0]
    bad = np.nonzero(face_indices >= V)[0]
    if bad.size:
        corner = int(bad[0])
        face = int(np.searchsorted(face_offsets, corner, side="right") - 1)
        raise MeshError(
            f"{fname}:{fline[face]}: face index {int(face_indices[corner]) + 1} out of range "
            f"(mesh has {V} vertices)"
        )

    normals = None
    if nrm and all_have_normals:
        normals = _per_position_normals(
            V, face_indices, np.array(nidx, dtype=np.int64), np.array(nrm, dtype=np.float64)
        )

    return Mesh(
        positions=positions,
        face_offsets=face_offsets,
        face_indices=face_indices,
        normals=normals,
        name=path.stem,
    )


def _per_position_normals(V: int, pidx: np.ndarray, nidx: np.ndarray, vn: np.ndarray):
    """Map per-corner normals to per-position ones; None if a position is inconsistent."""
    corner_n = vn[nidx]
    out = np.zeros((V, 3), dtype=np.float64)
    out[:, 2] = 1.0  # unreferenced positions
    out[pidx] = corner_n
    if not np.allclose(out[pidx], corner_n, rtol=0.0, atol=1e-6):
        return None
    return out


# ----------------------------------------------------------------------------
# Normals
# ----------------------------------------------------------------------------


def _next_corner(face_offsets: np.ndarray) -> np.ndarray:
    """Index of the next corner within the same face (wrapping)."""
    C = int(face_offsets[-1])
    nxt = np.arange(1, C + 1, dtype=np.int64)
    nxt[face_offsets[1:] - 1] = face_offsets[:-1]
    return nxt


def _prev_corner(face_offsets: np.ndarray) -> np.ndarray:
    C = int(face_offsets[-1])
    prv = np.arange(-1, C - 1, dtype=np.int64)
    prv[face_offsets[:-1]] = face_offsets[1:] - 1
    return prv


def polygon_area_vectors(points: np.ndarray, face_offsets: np.ndarray, face_indices: np.ndarray) -> np.ndarray:
    """(F, 3) Newell vectors (twice the vector area) of polygons.

    Each is the sum over edges of (p_i - p_0) x (p_{i+1} - p_0), which equals
    Newell's sum of p_i x p_{i+1} but with less cancellation.
    """
    face_offsets = np.asarray(face_offsets, dtype=np.int64)
    sizes = np.diff(face_offsets)
    if sizes.size and np.all(sizes == 3):
        tri = points[np.asarray(face_indices).reshape(-1, 3)]
        return np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    face_of_corner = np.repeat(np.arange(sizes.size), sizes)
    p0 = points[face_indices[face_offsets[:-1]]][face_of_corner]
    p = points[face_indices] - p0
    q = points[face_indices[_next_corner(face_offsets)]] - p0
    c = np.cross(p, q)
    return np.add.reduceat(c, face_offsets[:-1], axis=0) if sizes.size else np.zeros((0, 3))


def _unit(v: np.ndarray, fallback: np.ndarray | None = None):
    """Normalise rows; rows of length ~0 get ``fallback`` (default (0,0,1)). Returns (unit, ok)."""
    n = np.linalg.norm(v, axis=1)
    ok = (n > 0) & np.isfinite(n)
    out = np.empty_like(v, dtype=np.float64)
    out[ok] = v[ok] / n[ok, None]
    if fallback is None:
        out[~ok] = (0.0, 0.0, 1.0)
    else:
        out[~ok] = fallback[~ok]
    return out, ok


def face_normals(mesh: Mesh) -> np.ndarray:
    """(F, 3) unit face normals (Newell's method); degenerate faces get (0, 0, 1)."""
    area = polygon_area_vectors(mesh.positions, mesh.face_offsets, mesh.face_indices)
    return _unit(area)[0]


def weld_map(positions: np.ndarray) -> tuple[np.ndarray, int]:
    """Map each vertex to a representative id shared by all vertices at the same position.

    Returns ``(ids (V,) int64, count)``.  -0.0 and +0.0 are the same position.
    """
    p = np.asarray(positions, dtype=np.float64) + 0.0  # turns -0.0 into +0.0
    if p.shape[0] == 0:
        return np.zeros(0, dtype=np.int64), 0
    _, inverse = np.unique(p, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1).astype(np.int64)
    return inverse, int(inverse.max()) + 1


def vertex_normals(mesh: Mesh, mode: str = "area") -> np.ndarray:
    """(V, 3) unit vertex normals.

    mode ``area``: sum of the unnormalised face (Newell) vectors around the vertex;
    ``angle``: unit face normals weighted by the interior angle at the vertex;
    ``average``: plain mean of the unit face normals of the adjacent faces.

    Vertices at an identical position are welded for the computation.  A vertex
    whose sum is zero gets the normal of an adjacent non-degenerate face, or
    (0, 0, 1) if there is none.  Never returns NaN.
    """
    if mode not in NORMAL_MODES:
        raise ValueError(f"unknown normal mode {mode!r} (expected one of {', '.join(NORMAL_MODES)})")
    P = mesh.positions
    offs = mesh.face_offsets
    fi = mesh.face_indices
    V = P.shape[0]
    weld, W = weld_map(P)
    wi = weld[fi]  # welded id per corner
    sizes = np.diff(offs)
    face_of_corner = np.repeat(np.arange(sizes.size), sizes)

    area = polygon_area_vectors(P, offs, fi)
    fn, fok = _unit(area)

    if mode == "area":
        w = area[face_of_corner]
    elif mode == "average":
        w = fn[face_of_corner] * fok[face_of_corner, None]
    else:  # angle
        cur = P[fi]
        a = P[fi[_prev_corner(offs)]] - cur
        b = P[fi[_next_corner(offs)]] - cur
        ang = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))
        w = fn[face_of_corner] * (ang * fok[face_of_corner])[:, None]

    acc = np.empty((W, 3), dtype=np.float64)
    for k in range(3):
        acc[:, k] = np.bincount(wi, weights=w[:, k], minlength=W)

    # fallback: the normal of some adjacent non-degenerate face
    fb = np.zeros((W, 3), dtype=np.float64)
    fb[:, 2] = 1.0
    good = fok[face_of_corner]
    fb[wi[good]] = fn[face_of_corner][good]

    out_w, _ = _unit(acc, fallback=fb)
    out = out_w[weld]
    return out


# ----------------------------------------------------------------------------
# Procedural shapes
# ----------------------------------------------------------------------------


def uv_sphere(segments: int = 32, rings: int = 16, radius: float = 1.0) -> Mesh:
    """A UV sphere around the origin with its poles on the y axis.

    ``segments`` columns around y, ``rings`` bands from pole to pole: triangles at
    the poles, quads elsewhere.  Carries analytic unit normals.
    """
    segments = int(segments)
    rings = int(rings)
    if segments < 3:
        raise ValueError(f"uv_sphere: segments must be >= 3, got {segments}")
    if rings < 2:
        raise ValueError(f"uv_sphere: rings must be >= 2, got {rings}")
    if not (radius > 0 and math.isfinite(radius)):
        raise ValueError(f"uv_sphere: radius must be a positive number, got {radius}")
    theta = np.arange(1, rings) * (math.pi / rings)  # polar angle of interior rings
    phi = np.arange(segments) * (2.0 * math.pi / segments)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    ring_pts = np.stack(
        [st * np.sin(phi)[None, :], np.broadcast_to(ct, (rings - 1, segments)), st * np.cos(phi)[None, :]],
        axis=-1,
    ).reshape(-1, 3)
    unit = np.vstack([[0.0, 1.0, 0.0], ring_pts, [0.0, -1.0, 0.0]])
    north, south = 0, unit.shape[0] - 1

    def ring_vertex(r, s):  # r in 0..rings-2, s any int
        return 1 + r * segments + (np.asarray(s) % segments)

    s = np.arange(segments)
    # Counter-clockwise seen from outside.  phi grows from +z toward +x.
    top = np.stack([np.full(segments, north), ring_vertex(0, s), ring_vertex(0, s + 1)], axis=1)
    offsets = [np.arange(0, 3 * segments, 3)]
    indices = [top.reshape(-1)]
    base = 3 * segments
    if rings > 2:
        r = np.arange(rings - 2)[:, None]
        q = np.stack(
            [ring_vertex(r, s), ring_vertex(r + 1, s), ring_vertex(r + 1, s + 1), ring_vertex(r, s + 1)],
            axis=-1,
        ).reshape(-1, 4)
        offsets.append(base + np.arange(0, 4 * len(q), 4))
        indices.append(q.reshape(-1))
        base += 4 * len(q)
    bot = np.stack(
        [ring_vertex(rings - 2, s), np.full(segments, south), ring_vertex(rings - 2, s + 1)], axis=1
    )
    offsets.append(base + np.arange(0, 3 * segments, 3))
    indices.append(bot.reshape(-1))
    base += 3 * segments
    offsets.append(np.array([base]))
    return Mesh(
        positions=unit * float(radius),
        face_offsets=np.concatenate(offsets),
        face_indices=np.concatenate(indices),
        normals=unit.copy(),
        name="sphere",
    )


def quad(size: float = 2.0, tilt_deg: float = 0.0) -> Mesh:
    """One square face of side ``size`` in the z = 0 plane, centred on the origin, facing +z.

    Its normals are +z, unless ``tilt_deg`` is non-zero: then the normals of the
    two vertices at x = +size/2 are turned toward +x and those at x = -size/2
    toward -x by that angle (like a strip cut from a cylinder), which gives the
    quad a horizontal Gouraud ramp under a directional light.
    """
    if not (size > 0 and math.isfinite(size)):
        raise ValueError(f"quad: size must be a positive number, got {size}")
    if not (math.isfinite(tilt_deg) and abs(tilt_deg) < 90.0):
        raise ValueError(f"quad: tilt_deg must be in (-90, 90), got {tilt_deg}")
    h = 0.5 * float(size)
    positions = np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])
    t = math.radians(tilt_deg)
    side = np.sign(positions[:, 0])
    normals = np.stack([side * math.sin(t), np.zeros(4), np.full(4, math.cos(t))], axis=1)
    return Mesh(
        positions=positions,
        face_offsets=np.array([0, 4]),
        face_indices=np.array([0, 1, 2, 3]),
        normals=normals,
        name="quad",
    )
