"""Polygon meshes for the spanfx harness: OBJ and PLY loading, normals, procedural shapes.

A :class:`Mesh` keeps polygons as polygons.  Face ``f`` has the vertex indices
``face_indices[face_offsets[f]:face_offsets[f + 1]]`` (0-based, counter-clockwise
seen from the front).  :meth:`Mesh.triangulated` turns it into a triangle mesh
by fan triangulation.

OBJ support (:func:`load_obj`): statements ``v``, ``vn`` and ``f``; face vertices
written ``i``, ``i/t``, ``i/t/n`` or ``i//n``, with 1-based or negative
(relative) indices.  ``vt``, ``o``, ``g``, ``s``, ``usemtl``, ``mtllib``,
comments and any other statement are ignored.  Every problem raises
:class:`MeshError` whose message starts with ``FILE:LINE:``.

PLY support (:func:`load_ply`, through the ``plyfile`` library): ASCII and
binary files with a ``vertex`` element (properties ``x``, ``y``, ``z``; ``nx``,
``ny``, ``nz`` taken as file normals when all three are present) and a ``face``
element with a list property ``vertex_indices`` (or ``vertex_index``), 0-based.
Other elements and properties are ignored.  Every problem raises
:class:`MeshError` naming the file, the element and its row (counted from 0),
and for ASCII files the line: ``FILE:LINE: element 'face' row 3: ...``.
:func:`load_mesh` picks the reader from the file suffix.

Vertex normals (:func:`vertex_normals`) are computed with vertices that share an
identical position welded together, so duplicated seam vertices (the Utah
teapot has many) get one common normal.  :func:`crease_normals` computes them
per smoothing group instead: an edge whose two faces meet at more than the
crease angle stays sharp, and the vertices along it are split, one copy per
group, each with the normal of its own faces.

Procedural shapes (each with analytic normals in ``Mesh.normals``, used by
``normals = "file"``): :func:`uv_sphere`, :func:`quad`, :func:`icosphere`,
:func:`torus`, :func:`cylinder`, :func:`cube`, :func:`quad_grid`.  All are
counter-clockwise seen from outside (the front).
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

__all__ = [
    "MeshError",
    "Mesh",
    "load_obj",
    "load_ply",
    "load_mesh",
    "MESH_SUFFIXES",
    "crease_normals",
    "face_normals",
    "vertex_normals",
    "NORMAL_MODES",
    "fan_triangulate",
    "triangulate",
    "polygon_area_vectors",
    "weld_map",
    "uv_sphere",
    "quad",
    "icosphere",
    "torus",
    "cylinder",
    "cube",
    "quad_grid",
]

NORMAL_MODES = ("area", "angle", "average")
MESH_SUFFIXES = (".obj", ".ply")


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
        """A new mesh with every face triangulated: a convex face fanned, (v0, vi, vi+1), i = 1..n-2;
        a face that is not convex in its plane ear-clipped (triangulate)."""
        tri, _ = triangulate(self.face_offsets, self.face_indices, self.positions)
        normals = None if self.normals is None else self.normals.copy()
        return Mesh(
            positions=self.positions.copy(),
            face_offsets=np.arange(0, 3 * len(tri) + 1, 3, dtype=np.int64),
            face_indices=tri.reshape(-1),
            normals=normals,
            name=self.name,
        )


def triangulate(face_offsets: np.ndarray, face_indices: np.ndarray, positions: np.ndarray):
    """Triangulate polygons as fan_triangulate does, except that a face that is not convex in
    its plane is ear-clipped (polygons.ear_clip): a fan of a concave face covers what the face
    does not. positions are per vertex, (V, 2) (a plane already, e.g. the screen) or (V, 3) (each
    face seen along its Newell normal). Each face still gives n - 2 triangles, in its place."""
    from .polygons import ear_clip

    tris, face_of_tri = fan_triangulate(face_offsets, face_indices)
    offs = np.asarray(face_offsets, np.int64)
    sizes = np.diff(offs)
    if not np.any(sizes > 3):
        return tris, face_of_tri
    fi = np.asarray(face_indices, np.int64)
    pos = np.asarray(positions, np.float64)
    first_tri = np.cumsum(sizes - 2) - (sizes - 2)
    for n in np.unique(sizes[sizes > 3]):
        faces = np.nonzero(sizes == n)[0]
        corners = fi[offs[faces][:, None] + np.arange(n)]          # (F, n)
        xy = _in_plane(pos[corners])                                 # (F, n, 2)
        for k in np.nonzero(~_convex(xy))[0]:
            ear = np.array(ear_clip(xy[k, :, 0], xy[k, :, 1]), np.int64)
            f = faces[k]
            tris[first_tri[f]:first_tri[f] + len(ear)] = corners[k][ear]
    return tris, face_of_tri


def _in_plane(p: np.ndarray) -> np.ndarray:
    """(F, n, 2 or 3) corners -> (F, n, 2): 3-D faces with the axis of their Newell normal's
    largest component dropped (the projection that keeps the face's shape least distorted)."""
    if p.shape[-1] == 2:
        return p
    q = np.roll(p, -1, axis=1)
    nrm = np.stack([np.sum((p[..., 1] - q[..., 1]) * (p[..., 2] + q[..., 2]), axis=1),
                    np.sum((p[..., 2] - q[..., 2]) * (p[..., 0] + q[..., 0]), axis=1),
                    np.sum((p[..., 0] - q[..., 0]) * (p[..., 1] + q[..., 1]), axis=1)], axis=1)
    drop = np.argmax(np.abs(nrm), axis=1)
    keep = np.array([[1, 2], [2, 0], [0, 1]])[drop]                  # a right-handed pair per face
    return np.take_along_axis(p, keep[:, None, :].repeat(p.shape[1], axis=1), axis=2)


def _convex(xy: np.ndarray) -> np.ndarray:
    """(F, n, 2) outlines -> (F,): turning one way only (collinear corners allowed) and once
    around."""
    e = np.roll(xy, -1, axis=1) - xy
    cr = e[..., 0] * np.roll(e[..., 1], -1, axis=1) - e[..., 1] * np.roll(e[..., 0], -1, axis=1)
    scale = np.max(np.abs(e), axis=(1, 2)) ** 2
    cr = np.where(np.abs(cr) <= 1e-12 * scale[:, None], 0.0, cr)
    one_way = ~((cr > 0).any(axis=1) & (cr < 0).any(axis=1))
    ang = np.arctan2(e[..., 1], e[..., 0])
    d = np.roll(ang, -1, axis=1) - ang
    turn = np.sum((d + np.pi) % (2 * np.pi) - np.pi, axis=1)
    return one_way & (np.abs(np.abs(turn) - 2 * np.pi) < 1e-6)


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


# OBJ numbers as the format writes them: Python's int() and float() also take "1_0" (ten),
# non-ASCII digits and surrounding whitespace, which no OBJ writer means
_INT_RE = re.compile(r"[+-]?[0-9]+\Z")
_FLOAT_RE = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?\Z|[+-]?(inf|infinity|nan)\Z", re.I)
_MAX_INDEX = 1 << 40  # beyond any mesh a file of MESH_MAX_BYTES can hold


def _obj_int(tok: str) -> int:
    if not _INT_RE.match(tok):
        raise ValueError(tok)
    return int(tok)


def _obj_float(tok: str) -> float:
    if not _FLOAT_RE.match(tok):
        raise ValueError(tok)
    return float(tok)


def _parse_vec3(parts: list[str], where: str, kind: str) -> tuple[float, float, float]:
    if len(parts) < 4:
        raise MeshError(f"{where}: '{kind}' needs 3 numbers, got {len(parts) - 1}")
    try:
        x, y, z = _obj_float(parts[1]), _obj_float(parts[2]), _obj_float(parts[3])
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
        _obj_float(s)
        return True
    except ValueError:
        return False


def _read_bytes(path: str | PathLike) -> tuple[str, bytes]:
    """The file's name as messages give it, and its bytes; MeshError when it cannot be read."""
    from .inputs import MESH_MAX_BYTES, read_regular, shown

    fname = shown(Path(path))
    return fname, read_regular(path, "mesh file", MESH_MAX_BYTES, lambda m: MeshError(m.replace(": ", ":0: ", 1)))


def load_obj(path: str | PathLike) -> Mesh:
    """Load a Wavefront OBJ file.  Raises :class:`MeshError` (``FILE:LINE: ...``)."""
    fname, data = _read_bytes(path)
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
                        i = _obj_int(sub[0])
                        if len(sub) >= 2 and sub[1]:
                            _obj_int(sub[1])  # texture index: validated, not used
                        ni = _obj_int(sub[2]) if len(sub) == 3 and sub[2] else None
                    except ValueError:
                        raise MeshError(f"{fname}:{lineno}: bad number in face vertex {tok!r}") from None
                else:
                    try:
                        i = _obj_int(tok)
                    except ValueError:
                        raise MeshError(f"{fname}:{lineno}: bad number in face vertex {tok!r}") from None
                    ni = None
                if i > _MAX_INDEX or (ni is not None and abs(ni) > _MAX_INDEX):
                    big = i if i > _MAX_INDEX else ni
                    raise MeshError(f"{fname}:{lineno}: {'face' if big == i else 'normal'} index {big} out of range "
                                    f"(only {nv if big == i else len(nrm)} defined so far)")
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
        name=Path(path).stem,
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
# PLY loading
# ----------------------------------------------------------------------------


def _ply_header_lines(data: bytes) -> int | None:
    """Number of lines up to and including ``end_header`` (None if there is none)."""
    i = data.find(b"end_header")
    if i < 0:
        return None
    return data.count(b"\n", 0, i) + 1


def _ply_header_elements(data: bytes) -> list[tuple[str, int]]:
    """(name, count) of the elements declared in a PLY header, in order."""
    end = data.find(b"end_header")
    out = []
    for raw in data[: max(end, 0)].decode("ascii", errors="replace").splitlines():
        parts = raw.split()
        if len(parts) == 3 and parts[0] == "element":
            try:
                out.append((parts[1], int(parts[2])))
            except ValueError:
                pass
    return out


def _ply_is_ascii(data: bytes) -> bool:
    end = data.find(b"end_header")
    return any(raw.split()[:2] == [b"format", b"ascii"] for raw in data[: max(end, 0)].splitlines())


class _NoNegativeReads(io.BytesIO):
    """plyfile reads a binary list as stream.read(count * size): a negative count would read
    the rest of the file as the list. Refused: plyfile reports it as a malformed row."""

    negative = False

    def read(self, n=-1):
        if n is not None and n < 0 and self.tell() > 0:
            self.negative = True
            raise ValueError("negative list count")
        return super().read(n)


def load_ply(path: str | PathLike) -> Mesh:
    """Load a PLY file (ASCII or binary) through ``plyfile``.

    Raises :class:`MeshError`; its message names the file, the element and row
    (from 0) and, for ASCII files, the line: ``FILE:LINE: element 'face' row 3: ...``.
    """
    import plyfile  # imported here: only PLY meshes need it

    fname, data = _read_bytes(path)
    if not data.startswith(b"ply"):
        raise MeshError(f"{fname}:1: not a PLY file (expected 'ply' on the first line)")
    header_lines = _ply_header_lines(data)
    stream = _NoNegativeReads(data)
    try:
        ply = plyfile.PlyData.read(stream)
    except plyfile.PlyHeaderParseError as exc:
        line = exc.line if isinstance(exc.line, int) else 0
        raise MeshError(f"{fname}:{line}: bad PLY header: {exc.message}") from None
    except plyfile.PlyElementParseError as exc:
        name = exc.element.name if exc.element is not None else "?"
        row = exc.row if exc.row is not None else 0
        prop = f" property {exc.prop.name!r}:" if exc.prop is not None else ""
        where = f"{fname}: element {name!r} row {row}:"
        if header_lines is not None and _ply_is_ascii(data):
            before = 0
            for el_name, count in _ply_header_elements(data):
                if el_name == name:
                    break
                before += count
            where = f"{fname}:{header_lines + before + row + 1}: element {name!r} row {row}:"
        what = "a negative list count" if stream.negative else exc.message
        raise MeshError(f"{where}{prop} {what}") from None
    except (ValueError, TypeError, KeyError, IndexError, EOFError, MemoryError) as exc:
        raise MeshError(f"{fname}:0: not a readable PLY file: {exc}") from None

    text = ply.text
    offsets: dict[str, int] = {}
    n = 0
    for el in ply.elements:
        offsets[el.name] = n
        n += el.count

    def where(elem: str, row: int) -> str:
        if text and header_lines is not None:  # ASCII: one row per line
            return f"{fname}:{header_lines + offsets[elem] + row + 1}: element {elem!r} row {row}"
        return f"{fname}: element {elem!r} row {row}"

    names = [el.name for el in ply.elements]
    if "vertex" not in names:
        raise MeshError(f"{fname}:{header_lines or 0}: no 'vertex' element (elements: {', '.join(names) or 'none'})")
    vert = ply["vertex"]
    vprops = [p.name for p in vert.properties]
    for c in ("x", "y", "z"):
        if c not in vprops:
            raise MeshError(f"{fname}:{header_lines or 0}: element 'vertex' has no property {c!r} "
                            f"(properties: {', '.join(vprops) or 'none'})")
    if "face" not in names:
        raise MeshError(f"{fname}:{header_lines or 0}: empty mesh (no 'face' element)")
    face = ply["face"]
    fprops = {p.name: p for p in face.properties}
    key = next((k for k in ("vertex_indices", "vertex_index") if k in fprops), None)
    if key is None or not isinstance(fprops[key], plyfile.PlyListProperty):
        raise MeshError(f"{fname}:{header_lines or 0}: element 'face' has no list property 'vertex_indices' "
                        f"(properties: {', '.join(fprops) or 'none'})")
    if vert.count == 0:
        raise MeshError(f"{fname}:{header_lines or 0}: empty mesh (no vertices)")
    if face.count == 0:
        raise MeshError(f"{fname}:{header_lines or 0}: empty mesh (no faces)")

    vd = vert.data
    try:
        positions = np.stack([np.asarray(vd[c], dtype=np.float64) for c in ("x", "y", "z")], axis=1)
    except (TypeError, ValueError) as exc:
        raise MeshError(f"{fname}:{header_lines or 0}: element 'vertex': coordinates are not numbers ({exc})") from None
    bad = np.nonzero(~np.all(np.isfinite(positions), axis=1))[0]
    if bad.size:
        r = int(bad[0])
        raise MeshError(f"{where('vertex', r)}: non-finite coordinate ({', '.join(str(v) for v in positions[r])})")
    V = positions.shape[0]

    lists = face.data[key]
    sizes = np.fromiter((len(f) for f in lists), dtype=np.int64, count=len(lists))
    short = np.nonzero(sizes < 3)[0]
    if short.size:
        r = int(short[0])
        raise MeshError(f"{where('face', r)}: face has {int(sizes[r])} vertices, needs at least 3")
    try:
        flat = np.concatenate([np.asarray(f) for f in lists])
    except (TypeError, ValueError) as exc:
        raise MeshError(f"{fname}:{header_lines or 0}: element 'face': indices are not integers ({exc})") from None
    if flat.dtype.kind not in "iu":
        if flat.dtype.kind == "f" and np.all(np.isfinite(flat)) and np.all(flat == np.round(flat)):
            flat = flat.astype(np.int64)
        else:
            bad_c = int(np.nonzero(~(np.isfinite(flat) & (flat == np.round(flat))))[0][0]) if flat.dtype.kind == "f" else 0
            r = int(np.searchsorted(np.cumsum(sizes), bad_c, side="right"))
            raise MeshError(f"{where('face', r)}: face indices must be integers (type {flat.dtype})")
    flat = flat.astype(np.int64)
    face_offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    out = np.nonzero((flat < 0) | (flat >= V))[0]
    if out.size:
        c = int(out[0])
        r = int(np.searchsorted(face_offsets, c, side="right") - 1)
        raise MeshError(f"{where('face', r)}: face index {int(flat[c])} out of range "
                        f"(mesh has {V} vertices, indices from 0 to {V - 1})")

    normals = None
    if all(c in vprops for c in ("nx", "ny", "nz")):
        nrm = np.stack([np.asarray(vd[c], dtype=np.float64) for c in ("nx", "ny", "nz")], axis=1)
        badn = np.nonzero(~np.all(np.isfinite(nrm), axis=1))[0]
        if badn.size:
            r = int(badn[0])
            raise MeshError(f"{where('vertex', r)}: non-finite normal ({', '.join(str(v) for v in nrm[r])})")
        normals = nrm

    return Mesh(positions=positions, face_offsets=face_offsets, face_indices=flat, normals=normals,
                name=Path(path).stem)


def load_mesh(path: str | PathLike) -> Mesh:
    """Load an OBJ (``.obj``) or PLY (``.ply``) mesh, chosen by the file suffix (OBJ otherwise)."""
    if Path(path).suffix.lower() == ".ply":
        return load_ply(path)
    return load_obj(path)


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
    weld, W = weld_map(P)
    wi = weld[fi]  # welded id per corner
    w, fn, fok, face_of_corner = _corner_weights(P, offs, fi, mode)

    return _group_normals(wi, W, w, fn, fok, face_of_corner)[weld]


def _corner_weights(P: np.ndarray, offs: np.ndarray, fi: np.ndarray, mode: str):
    """Per corner: the weighted face normal it contributes in ``mode``; plus the unit face
    normals, their validity and each corner's face."""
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
    return w, fn, fok, face_of_corner


def _group_normals(group: np.ndarray, n: int, w: np.ndarray, fn: np.ndarray, fok: np.ndarray,
                   face_of_corner: np.ndarray) -> np.ndarray:
    """(n, 3) unit normals: the sum of the corner weights w of each group (group[corner] in
    0..n-1). A group whose sum is zero takes the normal of one of its non-degenerate faces, or
    (0, 0, 1) when it has none, so the result is never NaN."""
    acc = np.empty((n, 3), dtype=np.float64)
    for k in range(3):
        acc[:, k] = np.bincount(group, weights=w[:, k], minlength=n)
    fb = np.zeros((n, 3), dtype=np.float64)
    fb[:, 2] = 1.0
    good = fok[face_of_corner]
    fb[group[good]] = fn[face_of_corner][good]
    return _unit(acc, fallback=fb)[0]


def _components(n: int, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Connected components of the graph on 0..n-1 with edges (u[k], v[k]): (n,) labels, each
    the smallest member of its component (hooking and pointer jumping, all in numpy)."""
    lab = np.arange(n, dtype=np.int64)
    if u.size == 0:
        return lab
    while True:
        lu, lv = lab[u], lab[v]
        if np.array_equal(lu, lv):
            return lab
        m = np.minimum(lu, lv)
        new = lab.copy()
        np.minimum.at(new, lu, m)  # hook the larger root onto the smaller label
        np.minimum.at(new, lv, m)
        while True:  # compress
            nn = new[new]
            if np.array_equal(nn, new):
                break
            new = nn
        lab = new


def crease_normals(mesh: Mesh, mode: str = "area", crease_deg: float = 30.0):
    """Vertex normals with sharp creases: ``(split mesh, (V', 3) unit normals, sharp edge count)``.

    Edges are those of the polygons (a triangulation's diagonals inside a polygon are
    never edges here), between positions welded as in :func:`vertex_normals`, so
    duplicated seam vertices do not make an edge sharp.  An edge shared by exactly
    two faces is *smooth* when the angle between their unit face normals is at most
    ``crease_deg`` (or when either face is degenerate); an edge of one face (a
    border) or of three or more faces (non-manifold) separates its faces, and an
    edge whose faces meet at more than ``crease_deg`` is *sharp* (counted).  Around
    each welded position, the corners of faces joined through smooth edges form a
    smoothing group; each group's normal is the ``mode`` sum (area, angle, average)
    over its own faces only.  The returned mesh has the same faces with every
    vertex split into one copy per group that uses it (vertex order: by original
    vertex, then group), so a sharp edge becomes two edges with different normals.
    A mesh without sharp edges keeps its vertices; its normals then equal those of
    :func:`vertex_normals` (up to rounding).
    """
    if mode not in NORMAL_MODES:
        raise ValueError(f"unknown normal mode {mode!r} (expected one of {', '.join(NORMAL_MODES)})")
    crease = float(crease_deg)
    if not (0.0 <= crease <= 180.0):
        raise ValueError(f"crease_deg must be in [0, 180], got {crease_deg}")
    P = mesh.positions
    offs = mesh.face_offsets
    fi = mesh.face_indices
    C = fi.size
    weld, W = weld_map(P)
    wi = weld[fi]
    w, fn, fok, face_of_corner = _corner_weights(P, offs, fi, mode)

    # edges: corner c runs from wi[c] to wi[nxt[c]]
    nxt = _next_corner(offs)
    a, b = wi, wi[nxt]
    real = a != b
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * np.int64(max(W, 1)) + hi
    cand = np.nonzero(real)[0]
    order = cand[np.argsort(key[cand], kind="stable")]
    ks = key[order]
    if ks.size:
        _, start, counts = np.unique(ks, return_index=True, return_counts=True)
    else:
        start = counts = np.zeros(0, dtype=np.int64)
    two = counts == 2
    c1 = order[start[two]]
    c2 = order[start[two] + 1]
    f1, f2 = face_of_corner[c1], face_of_corner[c2]
    cross = np.linalg.norm(np.cross(fn[f1], fn[f2]), axis=1)
    dot = np.einsum("ij,ij->i", fn[f1], fn[f2])
    angle = np.degrees(np.arctan2(cross, dot))
    degenerate = ~fok[f1] | ~fok[f2]
    smooth = (f1 != f2) & (degenerate | (angle <= crease + 1e-9))
    sharp_edges = int(np.count_nonzero((f1 != f2) & ~smooth))
    c1, c2 = c1[smooth], c2[smooth]
    n1, n2 = nxt[c1], nxt[c2]
    same_dir = wi[c1] == wi[c2]  # faces disagree on orientation: match corners by position
    u = np.concatenate([c1, n1])
    v = np.concatenate([np.where(same_dir, c2, n2), np.where(same_dir, n2, c2)])
    group = _components(C, u, v)

    gn = _group_normals(group, C, w, fn, fok, face_of_corner)

    # split vertices: one per (original vertex, group)
    pair = fi * np.int64(C) + group
    uniq, first, inverse = np.unique(pair, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1).astype(np.int64)
    orig = fi[first]
    normals_file = None if mesh.normals is None else mesh.normals[orig]
    split = Mesh(positions=P[orig], face_offsets=offs.copy(), face_indices=inverse, normals=normals_file,
                 name=mesh.name)
    return split, gn[group[first]], sharp_edges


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


def _check_int(fn: str, name: str, v, lo: int, hi: int | None = None) -> int:
    if isinstance(v, bool) or int(v) != v:
        raise ValueError(f"{fn}: {name} must be an integer, got {v!r}")
    v = int(v)
    if v < lo or (hi is not None and v > hi):
        rng = f">= {lo}" if hi is None else f"in {lo} .. {hi}"
        raise ValueError(f"{fn}: {name} must be {rng}, got {v}")
    return v


def _check_pos(fn: str, name: str, v) -> float:
    v = float(v)
    if not (v > 0 and math.isfinite(v)):
        raise ValueError(f"{fn}: {name} must be a positive number, got {v}")
    return v


_ICOSAHEDRON_FACES = np.array([
    (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6),
    (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10),
    (8, 6, 7), (9, 8, 1)], dtype=np.int64)


def icosphere(subdivisions: int = 2, radius: float = 1.0) -> Mesh:
    """A geodesic sphere around the origin: an icosahedron whose triangles are split into four
    ``subdivisions`` times, every new vertex pushed out onto the sphere.

    20 * 4^subdivisions triangles, 10 * 4^subdivisions + 2 vertices, all nearly the same size
    (no poles, unlike :func:`uv_sphere`).  Carries analytic unit normals (position / radius).
    """
    subdivisions = _check_int("icosphere", "subdivisions", subdivisions, 0, 8)
    radius = _check_pos("icosphere", "radius", radius)
    t = (1.0 + math.sqrt(5.0)) / 2.0
    v = np.array([(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t),
                  (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)], dtype=np.float64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    f = _ICOSAHEDRON_FACES.copy()
    for _ in range(subdivisions):
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        key = np.sort(e, axis=1)
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        mid = v[uniq[:, 0]] + v[uniq[:, 1]]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        base = v.shape[0]
        v = np.vstack([v, mid])
        n = f.shape[0]
        ab, bc, ca = base + inv[:n], base + inv[n:2 * n], base + inv[2 * n:]
        a, b, c = f[:, 0], f[:, 1], f[:, 2]
        f = np.concatenate([np.stack([a, ab, ca], 1), np.stack([b, bc, ab], 1), np.stack([c, ca, bc], 1),
                            np.stack([ab, bc, ca], 1)])
    return Mesh(positions=v * radius, face_offsets=np.arange(0, 3 * f.shape[0] + 1, 3),
                face_indices=f.reshape(-1), normals=v.copy(), name="icosphere")


def torus(major: float = 1.0, minor: float = 0.35, segments: int = 32, rings: int = 16) -> Mesh:
    """A torus around the y axis, centred on the origin: the tube's centre line is the circle of
    radius ``major`` in the xz-plane, the tube's radius is ``minor`` (< major).

    ``segments`` quads around the y axis times ``rings`` around the tube.  Vertex (i, j) is at
    c + minor * n with c = major * (sin phi, 0, cos phi), phi = 2 pi i / segments (from +z toward
    +x, like the sphere), and the analytic unit normal n = cos theta * (sin phi, 0, cos phi) +
    sin theta * (0, 1, 0), theta = 2 pi j / rings (0 on the outer equator).
    """
    major = _check_pos("torus", "major", major)
    minor = _check_pos("torus", "minor", minor)
    if not minor < major:
        raise ValueError(f"torus: minor ({minor}) must be smaller than major ({major})")
    segments = _check_int("torus", "segments", segments, 3)
    rings = _check_int("torus", "rings", rings, 3)
    phi = np.arange(segments) * (2.0 * math.pi / segments)
    theta = np.arange(rings) * (2.0 * math.pi / rings)
    sp, cp = np.sin(phi)[:, None], np.cos(phi)[:, None]
    st, ct = np.sin(theta)[None, :], np.cos(theta)[None, :]
    n = np.stack([ct * sp, np.broadcast_to(st, (segments, rings)), ct * cp], axis=-1).reshape(-1, 3)
    c = np.stack([sp * major, np.zeros_like(sp), cp * major], axis=-1)
    c = np.broadcast_to(c, (segments, rings, 3)).reshape(-1, 3)
    pos = c + minor * n
    i = np.arange(segments)[:, None]
    j = np.arange(rings)[None, :]

    def vid(ii, jj):
        return (ii % segments) * rings + (jj % rings)

    q = np.stack([vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)], axis=-1).reshape(-1, 4)
    return Mesh(positions=pos, face_offsets=np.arange(0, 4 * q.shape[0] + 1, 4), face_indices=q.reshape(-1),
                normals=n.copy(), name="torus")


def cylinder(segments: int = 32, radius: float = 1.0, height: float = 2.0, caps: bool = True) -> Mesh:
    """A cylinder around the y axis from y = -height/2 to +height/2: ``segments`` side quads and,
    with ``caps``, two discs of ``segments`` triangles each around a centre vertex.

    The side and the caps have their own vertices along the two rims, so the analytic normals
    (radial (sin phi, 0, cos phi) on the side, -y and +y on the caps) are sharp there; the rims
    weld together for computed normals (use crease_deg to keep them sharp).
    """
    segments = _check_int("cylinder", "segments", segments, 3)
    radius = _check_pos("cylinder", "radius", radius)
    height = _check_pos("cylinder", "height", height)
    h = 0.5 * height
    phi = np.arange(segments) * (2.0 * math.pi / segments)
    ring = np.stack([np.sin(phi), np.zeros(segments), np.cos(phi)], axis=1)
    bottom = ring * radius + [0.0, -h, 0.0]
    top = ring * radius + [0.0, h, 0.0]
    s = np.arange(segments)
    s1 = (s + 1) % segments
    pos = [bottom, top]
    nrm = [ring, ring]
    faces = [np.stack([s, s1, segments + s1, segments + s], axis=1)]  # seen from outside: CCW
    sizes = [np.full(segments, 4)]
    if caps:
        base = 2 * segments
        pos += [top, bottom, [[0.0, h, 0.0]], [[0.0, -h, 0.0]]]
        up = np.tile([0.0, 1.0, 0.0], (segments, 1))
        nrm += [up, -up, [[0.0, 1.0, 0.0]], [[0.0, -1.0, 0.0]]]
        ct, cb = base + 2 * segments, base + 2 * segments + 1
        faces.append(np.stack([np.full(segments, ct), base + s, base + s1], axis=1))  # top, seen from +y
        faces.append(np.stack([np.full(segments, cb), base + segments + s1, base + segments + s], axis=1))
        sizes += [np.full(segments, 3), np.full(segments, 3)]
    fi = np.concatenate([f.reshape(-1) for f in faces])
    sz = np.concatenate(sizes)
    return Mesh(positions=np.vstack(pos), face_offsets=np.concatenate([[0], np.cumsum(sz)]), face_indices=fi,
                normals=np.vstack(nrm), name="cylinder")


def cube(size: float = 2.0) -> Mesh:
    """An axis-aligned cube of side ``size`` centred on the origin: 6 quads with 4 vertices each
    (24 in all), so the analytic normals are the face normals (computed normals weld the three
    copies of each corner; crease_deg below 90 keeps the faces flat)."""
    size = _check_pos("cube", "size", size)
    h = 0.5 * size
    faces = []
    normals = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            v = np.cross(n, u)  # (u, v, n) right-handed: u then v is counter-clockwise seen from outside
            c = n * h
            faces.append([c - h * u - h * v, c + h * u - h * v, c + h * u + h * v, c - h * u + h * v])
            normals.append([n] * 4)
    return Mesh(positions=np.array(faces).reshape(-1, 3), face_offsets=np.arange(0, 25, 4),
                face_indices=np.arange(24), normals=np.array(normals).reshape(-1, 3), name="cube")


def quad_grid(nx: int = 8, ny: int = 8, size: float = 2.0, jitter: float = 0.0, seed: int = 0,
              tilt_deg: float = 0.0, aspect: float = 1.0, checker_deg: float = 0.0) -> Mesh:
    """A rectangle ``size`` wide and ``size * aspect`` high in the z = 0 plane, centred on the
    origin and facing +z, cut into ``nx`` x ``ny`` quads (cells of size/nx by size aspect/ny).

    ``jitter`` (0 .. 0.45) moves every interior vertex by a random amount of up to that fraction
    of a cell in x and in y (uniform, from ``numpy.random.default_rng(seed)``; the border stays
    straight); the quads stay simple, and a quad that becomes non-convex starts at its reflex
    vertex so that fan triangulation stays inside it.  Normals: +z, unless ``tilt_deg`` is
    non-zero: then the normal at (x, y) is normalize(x / h tan t, y / h tan t, 1), h = size / 2,
    t = tilt_deg (a patch cut from a dome: t at the middle of each side, more at the corners),
    h the half width or half height.  ``checker_deg`` turns the normal of every other vertex
    (column + row odd) by that angle about the y axis: lit, the vertex colours form a
    checkerboard, which shows how the interpolation between vertices bends.
    """
    nx = _check_int("quad_grid", "nx", nx, 1)
    ny = _check_int("quad_grid", "ny", ny, 1)
    size = _check_pos("quad_grid", "size", size)
    jitter = float(jitter)
    if not (0.0 <= jitter <= 0.45):
        raise ValueError(f"quad_grid: jitter must be in [0, 0.45], got {jitter}")
    seed = _check_int("quad_grid", "seed", seed, 0)
    if not (math.isfinite(tilt_deg) and abs(tilt_deg) < 90.0):
        raise ValueError(f"quad_grid: tilt_deg must be in (-90, 90), got {tilt_deg}")
    if not (math.isfinite(checker_deg) and abs(checker_deg) < 90.0):
        raise ValueError(f"quad_grid: checker_deg must be in (-90, 90), got {checker_deg}")
    aspect = _check_pos("quad_grid", "aspect", aspect)
    h, hy = 0.5 * size, 0.5 * size * aspect
    cx, cy = size / nx, size * aspect / ny
    gx, gy = np.meshgrid(np.arange(nx + 1) * cx - h, np.arange(ny + 1) * cy - hy)  # (ny+1, nx+1)
    if jitter > 0 and nx > 1 and ny > 1:
        rng = np.random.default_rng(seed)
        d = rng.uniform(-jitter, jitter, size=(ny - 1, nx - 1, 2))
        gx[1:-1, 1:-1] += d[..., 0] * cx
        gy[1:-1, 1:-1] += d[..., 1] * cy
    pos = np.stack([gx.reshape(-1), gy.reshape(-1), np.zeros(gx.size)], axis=1)
    i = np.arange(nx)[None, :]
    j = np.arange(ny)[:, None]

    def vid(ii, jj):
        return jj * (nx + 1) + ii

    q = np.stack([vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)], axis=-1).reshape(-1, 4)
    # a non-convex quad (at most one reflex corner) starts at that corner
    p = pos[q][:, :, :2]
    e_in = p - np.roll(p, 1, axis=1)
    e_out = np.roll(p, -1, axis=1) - p
    turn = e_in[..., 0] * e_out[..., 1] - e_in[..., 1] * e_out[..., 0]
    reflex = turn < 0
    start = np.where(reflex.any(axis=1), np.argmax(reflex, axis=1), 0)
    q = np.take_along_axis(q, (start[:, None] + np.arange(4)[None, :]) % 4, axis=1)
    t = math.tan(math.radians(tilt_deg))
    nrm = np.stack([pos[:, 0] * t / h, pos[:, 1] * t / hy, np.ones(pos.shape[0])], axis=1)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    if checker_deg != 0.0:
        odd = ((np.arange(nx + 1)[None, :] + np.arange(ny + 1)[:, None]) % 2 == 1).reshape(-1)
        c, s_ = math.cos(math.radians(checker_deg)), math.sin(math.radians(checker_deg))
        x0, z0 = nrm[odd, 0].copy(), nrm[odd, 2].copy()
        nrm[odd, 0] = c * x0 + s_ * z0
        nrm[odd, 2] = -s_ * x0 + c * z0
    return Mesh(positions=pos, face_offsets=np.arange(0, 4 * q.shape[0] + 1, 4), face_indices=q.reshape(-1),
                normals=nrm, name="quad_grid")
