"""Float64 geometry stage: scene -> screen-space primitives for the span engine.

Conventions
-----------
* World and eye space are right-handed; the camera looks down -z in eye space
  (OpenGL).  :func:`perspective` and :func:`orthographic` map eye depth
  ``-near .. -far`` to NDC ``-1 .. 1``; window depth is ``z = (ndc_z + 1) / 2``
  in [0, 1], 0 at near.
* Screen space is in pixels with the origin at the top-left corner of the
  image, x to the right and y DOWN.  Pixel (i, j) covers [i, i+1) x [j, j+1);
  its centre is (i + 0.5, j + 0.5).  The camera target projects to
  (width / 2, height / 2).
* Faces are counter-clockwise seen from the front (OBJ convention).  Since
  screen y points down, a front face has a negative shoelace area in screen
  coordinates.  Objects with a mirroring model matrix (odd number of negative
  scale factors) are handled.

Pipeline of :func:`screen_primitives`, per object: model matrix; vertex
normals (area / angle / average computed on the polygon mesh, per smoothing
group with ``crease_deg``, or the file's); eye space (normals with the inverse
transpose); lit vertex colours and light vectors; primitives (polygons fan-
triangulated unless ``keep_polygons``; a kept polygon that is not convex on
screen is fan-triangulated anyway); then each primitive is, in this order,
clipped against the near plane if it crosses it (Sutherland-Hodgman in eye
space, keeping the part beyond z = -near; the new vertices interpolate
position, colour, normal and the light vectors; the clipped polygon is fan-
triangulated unless the object keeps polygons and it is convex on screen;
``clipped_near`` counts such primitives, ``clip_extra`` the primitives the
triangulation added), dropped if it lies entirely in front of the near plane
(``culled_near``), dropped if back-facing or of zero screen area
(``culled_backface``), dropped if any vertex lies beyond the far plane, any
vertex is outside the guard band ``|x|, |y| < guard`` or it is entirely
outside the image (``culled_outside``).  ``faces_in`` counts primitives after
triangulation and before clipping, so ``faces_in + clip_extra = culled_backface
+ culled_near + culled_outside + prims_out``.  The survivors of all objects are
sorted back to front by mean window depth (stable: ties keep object order, then
face order).  The camera projects in perspective (:func:`perspective`) or
orthographically (:func:`orthographic`).  docs/scenes.md describes it all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from . import polygons
from .mesh import Mesh, crease_normals, triangulate, vertex_normals
from .scene import SceneError, object_mesh

__all__ = [
    "look_at",
    "perspective",
    "orthographic",
    "projection_matrix",
    "clip_polygon_near",
    "model_matrix",
    "viewport",
    "shade_vertices",
    "ScreenPrims",
    "screen_primitives",
    "SHADING_CODES",
]

SHADING_CODES = {"flat": 0, "gouraud": 1, "phong": 2}
_VIEWER = np.array([0.0, 0.0, 1.0])


# ----------------------------------------------------------------------------
# matrices
# ----------------------------------------------------------------------------


def _vec3(v, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,):
        raise ValueError(f"{name}: expected 3 numbers, got {a.size}")
    return a


def look_at(eye, target, up) -> np.ndarray:
    """4x4 view matrix (gluLookAt): eye at the origin looking down -z, ``up`` roughly +y."""
    eye = _vec3(eye, "eye")
    target = _vec3(target, "target")
    up = _vec3(up, "up")
    f = target - eye
    fn = np.linalg.norm(f)
    if fn == 0:
        raise ValueError("look_at: eye and target coincide")
    f = f / fn
    s = np.cross(f, up)
    sn = np.linalg.norm(s)
    if sn <= 1e-12 * max(np.linalg.norm(up), 1e-300):
        raise ValueError("look_at: up is parallel to the viewing direction")
    s = s / sn
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[0, 3], m[1, 3], m[2, 3] = -s @ eye, -u @ eye, f @ eye
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """4x4 OpenGL projection (gluPerspective): eye z in [-near, -far] -> NDC z in [-1, 1]."""
    if not (0 < fov_y_deg < 180):
        raise ValueError(f"perspective: fov_y_deg must be in (0, 180), got {fov_y_deg}")
    if not (aspect > 0 and 0 < near < far):
        raise ValueError(f"perspective: need aspect > 0 and 0 < near < far (got {aspect}, {near}, {far})")
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def orthographic(height: float, aspect: float, near: float, far: float) -> np.ndarray:
    """4x4 OpenGL orthographic projection (glOrtho) of a view ``height`` world units high and
    ``height * aspect`` wide, centred on the view axis: eye z in [-near, -far] -> NDC z in [-1, 1], w = 1."""
    if not (height > 0 and math.isfinite(height)):
        raise ValueError(f"orthographic: height must be a positive number, got {height}")
    if not (aspect > 0 and 0 < near < far):
        raise ValueError(f"orthographic: need aspect > 0 and 0 < near < far (got {aspect}, {near}, {far})")
    m = np.zeros((4, 4))
    m[0, 0] = 2.0 / (height * aspect)
    m[1, 1] = 2.0 / height
    m[2, 2] = -2.0 / (far - near)
    m[2, 3] = -(far + near) / (far - near)
    m[3, 3] = 1.0
    return m


def projection_matrix(camera, aspect: float) -> np.ndarray:
    """The camera's 4x4 projection: :func:`perspective` (fov_deg) or :func:`orthographic` (ortho_height)."""
    if getattr(camera, "projection", "perspective") == "orthographic":
        return orthographic(camera.ortho_height, aspect, camera.near, camera.far)
    return perspective(camera.fov_deg, aspect, camera.near, camera.far)


def _rot(axis: int, deg: float) -> np.ndarray:
    r = math.radians(deg)
    c, s = math.cos(r), math.sin(r)
    m = np.eye(4)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def model_matrix(translate=(0.0, 0.0, 0.0), rotate_deg=(0.0, 0.0, 0.0), scale=1.0) -> np.ndarray:
    """4x4 model matrix T * Rz * Ry * Rx * S: scale, then rotate about X, then Y, then Z, then translate."""
    t = _vec3(translate, "translate")
    r = _vec3(rotate_deg, "rotate_deg")
    s = np.asarray(scale, dtype=np.float64).reshape(-1)
    if s.size == 1:
        s = np.repeat(s, 3)
    if s.shape != (3,):
        raise ValueError(f"scale: expected 1 or 3 numbers, got {s.size}")
    m = np.diag([s[0], s[1], s[2], 1.0])
    m = _rot(0, r[0]) @ m
    m = _rot(1, r[1]) @ m
    m = _rot(2, r[2]) @ m
    m[:3, 3] += t
    return m


def viewport(ndc_xyz: np.ndarray, width: int, height: int):
    """NDC (N, 3) -> (x, y, z) pixel coordinates (y down) and window depth [0, 1]."""
    x = (ndc_xyz[:, 0] + 1.0) * (0.5 * width)
    y = (1.0 - ndc_xyz[:, 1]) * (0.5 * height)
    z = (ndc_xyz[:, 2] + 1.0) * 0.5
    return x, y, z


# ----------------------------------------------------------------------------
# lighting
# ----------------------------------------------------------------------------


def _unit_rows(v: np.ndarray, fallback=(0.0, 0.0, 1.0)) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    ok = (n > 0) & np.isfinite(n)
    out = np.where(ok, v / np.where(ok, n, 1.0), np.asarray(fallback, dtype=np.float64))
    return out


def light_vectors(lights: Sequence, pos_eye: np.ndarray, view: np.ndarray | None,
                  viewer: str = "infinite") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per point and light: the unit vector toward the light L, the unit half vector
    H = normalize(L + V) and the light's colour times intensity.

    Shapes (N, K, 3), (N, K, 3), (K, 3). Directional lights: L = normalize(-direction); point
    lights: L = normalize(position - p). V = (0, 0, 1) for an infinite viewer, normalize(-p)
    (toward the eye at the origin) for a local one. Light directions and positions are world
    space when ``view`` (the 4x4 view matrix) is given, else already eye space. A zero vector
    stays zero (no light from it).
    """
    P = np.asarray(pos_eye, dtype=np.float64).reshape(-1, 3)
    n = P.shape[0]
    M = None if view is None else np.asarray(view, dtype=np.float64)
    V = _unit_rows(-P, fallback=(0.0, 0.0, 1.0)) if viewer == "local" else np.broadcast_to(_VIEWER, (n, 3))
    Ls, Hs, Cs = [], [], []
    for light in lights:
        if getattr(light, "type", "directional") == "point":
            q = np.asarray(light.position, dtype=np.float64)
            if M is not None:
                q = M[:3, :3] @ q + M[:3, 3]
            L = _unit_rows(q[None, :] - P, fallback=(0.0, 0.0, 0.0))
        else:
            d = -np.asarray(light.direction, dtype=np.float64)
            if M is not None:
                d = M[:3, :3] @ d
            dn = np.linalg.norm(d)
            L = np.broadcast_to(d / dn if dn > 0 else np.zeros(3), (n, 3))
        Ls.append(L)
        Hs.append(_unit_rows(L + V, fallback=(0.0, 0.0, 0.0)))
        Cs.append(float(light.intensity) * np.asarray(light.color, dtype=np.float64))
    k = len(Ls)
    if k == 0:
        return np.zeros((n, 0, 3)), np.zeros((n, 0, 3)), np.zeros((0, 3))
    return np.stack(Ls, axis=1), np.stack(Hs, axis=1), np.array(Cs).reshape(k, 3)


def shade_vertices(
    normal_eye: np.ndarray,
    pos_eye: np.ndarray,
    material,
    lights: Iterable,
    ambient_light: Sequence[float] = (0.0, 0.0, 0.0),
    view: np.ndarray | None = None,
    viewer: str = "infinite",
) -> np.ndarray:
    """(N, 3) float64 colours (not clamped), the model shared by Gouraud and flat shading and
    evaluated per pixel by the Phong path (rtl_model/shader.h):

    colour = ambient * ambient_light + sum_l intensity * colour_l *
             (diffuse * max(0, N.L) + specular * max(0, N.H)^shininess * [N.L > 0])

    with L, H from :func:`light_vectors` (directional or point lights, infinite or local viewer).
    """
    N = _unit_rows(np.asarray(normal_eye, dtype=np.float64).reshape(-1, 3))
    amb = np.asarray(material.ambient, dtype=np.float64)
    dif = np.asarray(material.diffuse, dtype=np.float64)
    spe = np.asarray(material.specular, dtype=np.float64)
    shin = float(material.shininess)
    out = np.broadcast_to(amb * np.asarray(ambient_light, dtype=np.float64), N.shape).copy()
    L, H, C = light_vectors(list(lights), np.asarray(pos_eye, dtype=np.float64).reshape(-1, 3), view, viewer)
    for k in range(C.shape[0]):
        ndl = np.einsum("ij,ij->i", N, L[:, k])
        ndh = np.maximum(np.einsum("ij,ij->i", N, H[:, k]), 0.0)
        diff = np.maximum(ndl, 0.0)
        spec = np.where(ndl > 0, ndh**shin, 0.0)
        out += C[k] * (dif * diff[:, None] + spe * spec[:, None])
    return out


# ----------------------------------------------------------------------------
# screen primitives
# ----------------------------------------------------------------------------


@dataclass
class ScreenPrims:
    """Screen-space primitives in drawing (painter's) order.

    Vertices are per primitive: vertex k of primitive p is ``prim_offsets[p] + k``.
    """

    width: int
    height: int
    prim_offsets: np.ndarray  # (P+1,) int64
    prim_shading: np.ndarray  # (P,) uint8: 0 flat, 1 gouraud, 2 phong
    x: np.ndarray  # (V,) float64 pixels, right
    y: np.ndarray  # (V,) float64 pixels, down
    z: np.ndarray  # (V,) float64 window depth [0, 1], 0 near
    color: np.ndarray  # (V, 3) float64 lit vertex colour
    flat_color: np.ndarray  # (P, 3) float64 colour at the centroid with the face normal
    normal: np.ndarray  # (V, 3) float64 unit eye-space vertex normal
    stats: dict = field(default_factory=dict)
    # Phong: per-primitive material, per-frame lights (directional, infinite viewer)
    prim_material: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))  # (P,) index
    mat_ambient: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))   # (M, 3) ka * ambient light
    mat_diffuse: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))  # (M, K, 3) kd * light
    mat_specular: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))  # (M, K, 3) ks * light
    mat_shininess: np.ndarray = field(default_factory=lambda: np.zeros(0))     # (M,) exponent
    light_dir: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))    # (K, 3) unit, toward the light, eye
    light_half: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))   # (K, 3) unit normalize(L + V)
    light_interp: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))  # (K,) L, H vary per vertex
    vlight: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))    # (V, K, 3) per-vertex unit L
    vhalf: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))     # (V, K, 3) per-vertex unit H
    invw: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (V,) 1/w of clip space; 1 orthographic, absent: 1


def frame_lights(scene, view: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per light: the frame-constant L and H (eye space, as for a point at the eye-space origin
    seen along -z), its colour times intensity, and whether its L and H vary over the frame and
    must be interpolated (a point light, or any light with a local viewer): (K, 3) x 3, (K,)."""
    origin = np.array([[0.0, 0.0, -1.0]])
    L, H, C = light_vectors(scene.lights, origin, view, "infinite")
    varies = np.array([getattr(l, "type", "directional") == "point" or scene.camera.viewer == "local"
                       for l in scene.lights], dtype=bool)
    return L[0], H[0], C, varies


def _next_in_prim(offsets: np.ndarray) -> np.ndarray:
    C = int(offsets[-1])
    nxt = np.arange(1, C + 1, dtype=np.int64)
    if offsets.size > 1:
        nxt[offsets[1:] - 1] = offsets[:-1]
    return nxt


def _prim_sum(values: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    if offsets.size <= 1:
        return np.zeros((0,) + values.shape[1:], dtype=np.float64)
    return np.add.reduceat(values, offsets[:-1], axis=0)


def _convex_mask(sx, sy, offsets, corner_v) -> np.ndarray:
    """(P,) True where the polygon is strictly convex on screen (either orientation)."""
    nxt = _next_in_prim(offsets)
    x, y = sx[corner_v], sy[corner_v]
    ex, ey = x[nxt] - x, y[nxt] - y  # edge from corner c to next
    ex2, ey2 = ex[nxt], ey[nxt]  # following edge
    cr = ex * ey2 - ey * ex2
    turn = np.arctan2(cr, ex * ex2 + ey * ey2)
    pos = _prim_sum((cr > 0).astype(np.int64), offsets)
    neg = _prim_sum((cr < 0).astype(np.int64), offsets)
    tot = np.abs(_prim_sum(turn, offsets))
    return ((pos == 0) | (neg == 0)) & (np.abs(tot - 2 * np.pi) < 1e-6)


def _object_prims(index: int, obj, mesh: Mesh, view: np.ndarray, proj: np.ndarray, scene, width: int, height: int,
                  guard: float, stats: dict, interp: str = "affine"):
    """Screen primitives of one object (unsorted): dict of per-prim / per-corner arrays."""
    M = model_matrix(obj.translate, obj.rotate_deg, obj.scale)
    MV = view @ M
    # --- vertex normals in model space
    crease = getattr(obj, "crease_deg", None)
    if obj.normals == "file":
        if mesh.normals is None:
            fname = scene.path.name if getattr(scene, "path", None) is not None else scene.name
            raise SceneError(
                f"{fname}: objects[{index}].normals: 'file' needs a mesh with one normal per position "
                f"(mesh {mesh.name!r} has none or inconsistent ones); use area, angle or average"
            )
        nrm = np.array(mesh.normals, dtype=np.float64)
        # a zero-length normal in the file has no direction: the area-weighted normal of the
        # vertex takes its place, and the replacement is counted
        bad = ~(np.linalg.norm(nrm, axis=1) > 1e-12)
        if bad.any():
            nrm[bad] = vertex_normals(mesh, "area")[bad]
            stats["normals_replaced"] = stats.get("normals_replaced", 0) + int(bad.sum())
    elif crease is not None:
        # per smoothing group: vertices along sharp edges are split, one copy per group
        mesh, nrm, sharp = crease_normals(mesh, obj.normals, crease)
        stats["sharp_edges"] = stats.get("sharp_edges", 0) + sharp
    else:
        nrm = vertex_normals(mesh, obj.normals)

    P = mesh.positions
    V = P.shape[0]
    ph = np.hstack([P, np.ones((V, 1))])
    eye = ph @ MV.T  # (V, 4)
    eye3 = eye[:, :3]
    nmat = np.linalg.inv(MV[:3, :3]).T
    n_eye = _unit_rows(nrm @ nmat.T)
    clip = eye @ proj.T
    w = clip[:, 3]
    near, far = scene.camera.near, scene.camera.far
    before_near = eye3[:, 2] > -near  # between the near plane and the eye, or behind the eye
    beyond_far = eye3[:, 2] < -far
    safe_w = np.where(before_near, 1.0, w)
    ndc = clip[:, :3] / safe_w[:, None]
    sx, sy, sz = viewport(ndc, width, height)
    sq = 1.0 / safe_w  # 1/w: affine in screen space, the weight of perspective-correct interpolation

    # --- primitives (corner lists)
    offs = mesh.face_offsets
    fi = mesh.face_indices
    sizes = np.diff(offs)
    if obj.keep_polygons:
        p_offs, corner_v = offs, fi
        big = sizes > 3
        if np.any(big):
            ok_near = ~_prim_any(before_near, offs, fi)
            split = big & ok_near & ~_convex_mask(sx, sy, offs, fi)
            if np.any(split):
                p_offs, corner_v = _split_nonconvex(offs, fi, split, mesh.positions)
    elif np.all(sizes == 3):
        p_offs, corner_v = offs, fi
    else:
        tris, _ = triangulate(offs, fi, mesh.positions)
        p_offs = np.arange(0, 3 * len(tris) + 1, 3, dtype=np.int64)
        corner_v = tris.reshape(-1)
    p_offs = np.asarray(p_offs, dtype=np.int64)
    corner_v = np.asarray(corner_v, dtype=np.int64)
    nprim = p_offs.size - 1
    stats["faces_in"] += nprim

    mat = obj.material
    viewer = scene.camera.viewer
    vcol = shade_vertices(n_eye, eye3, mat, scene.lights, scene.ambient_light, view=view, viewer=viewer)
    vL, vH, _ = light_vectors(scene.lights, eye3, view, viewer)

    # --- near-plane clipping: primitives with some (not all) vertices in front of the plane
    src = None  # pre-clip primitive of each primitive, when clipping changed the list
    pre_offs, pre_corner = p_offs, corner_v
    n_front = _prim_sum(before_near[corner_v].astype(np.int64), p_offs)
    straddle = (n_front > 0) & (n_front < np.diff(p_offs))
    if np.any(straddle):
        verts = {"eye": eye3, "normal": n_eye, "color": vcol, "vlight": vL, "vhalf": vH}
        new_verts, p_offs, corner_v, src, extra, clipped = _clip_near(p_offs, corner_v, straddle, verts, near,
                                                                      obj.keep_polygons, proj, width, height)
        nv = new_verts["eye"]
        if nv.shape[0]:
            ch = np.hstack([nv, np.ones((nv.shape[0], 1))]) @ proj.T
            nx_, ny_, _ = viewport(ch[:, :3] / ch[:, 3:4], width, height)
            nz_ = np.zeros(nv.shape[0])  # on the near plane: window depth 0 exactly
            sx, sy, sz = np.concatenate([sx, nx_]), np.concatenate([sy, ny_]), np.concatenate([sz, nz_])
            sq = np.concatenate([sq, 1.0 / ch[:, 3]])
            eye3 = np.vstack([eye3, nv])
            n_eye = np.vstack([n_eye, new_verts["normal"]])
            vcol = np.vstack([vcol, new_verts["color"]])
            vL = np.concatenate([vL, new_verts["vlight"]])
            vH = np.concatenate([vH, new_verts["vhalf"]])
            before_near = np.concatenate([before_near, np.zeros(nv.shape[0], bool)])
            beyond_far = np.concatenate([beyond_far, nv[:, 2] < -far])
        stats["clipped_near"] += clipped
        stats["clip_extra"] += extra
        nprim = p_offs.size - 1

    # --- culling
    cull_near = _prim_any(before_near[corner_v], p_offs)  # after clipping: entirely in front
    nxt = _next_in_prim(p_offs)
    cx, cy = sx[corner_v], sy[corner_v]
    shoelace = 0.5 * _prim_sum(cx * cy[nxt] - cx[nxt] * cy, p_offs)
    front_area = -shoelace  # y is down: counter-clockwise fronts have negative shoelace area
    if np.linalg.det(M[:3, :3]) < 0:
        front_area = -front_area
    cull_back = ~cull_near & ~(front_area > 0)
    alive = ~cull_near & ~cull_back
    out_far = _prim_any(beyond_far[corner_v], p_offs)
    minx = np.minimum.reduceat(cx, p_offs[:-1]) if nprim else np.zeros(0)
    maxx = np.maximum.reduceat(cx, p_offs[:-1]) if nprim else np.zeros(0)
    miny = np.minimum.reduceat(cy, p_offs[:-1]) if nprim else np.zeros(0)
    maxy = np.maximum.reduceat(cy, p_offs[:-1]) if nprim else np.zeros(0)
    off_screen = (maxx <= 0) | (minx >= width) | (maxy <= 0) | (miny >= height)
    cull_out = alive & (out_far | off_screen)
    alive &= ~cull_out
    stats["culled_near"] += int(cull_near.sum())
    stats["culled_backface"] += int(cull_back.sum())
    stats["culled_outside"] += int(cull_out.sum())

    # --- survivors
    keep = np.nonzero(alive)[0]
    k_offs, kv = _gather(p_offs, corner_v, keep)
    k_sizes = np.diff(k_offs)

    # flat: face normal (Newell, eye space) at the centroid, of the primitive as it was before
    # clipping (the pieces of a clipped primitive share its colour)
    if src is None:
        f_offs, fv = k_offs, kv
    else:
        f_offs, fv = _gather(pre_offs, pre_corner, src[keep])
    f_sizes = np.diff(f_offs)
    knxt = _next_in_prim(f_offs)
    pe = eye3[fv]
    if keep.size:
        p0 = np.repeat(pe[f_offs[:-1]], f_sizes, axis=0)
        fnorm = _prim_sum(np.cross(pe - p0, pe[knxt] - p0), f_offs)
        if np.linalg.det(M[:3, :3]) < 0:
            fnorm = -fnorm
        centroid = _prim_sum(pe, f_offs) / f_sizes[:, None]
        fcol = shade_vertices(_unit_rows(fnorm), centroid, mat, scene.lights, scene.ambient_light, view=view,
                              viewer=viewer)
        depth = _prim_sum(sz[kv], k_offs) / k_sizes
    else:
        fcol = np.zeros((0, 3))
        depth = np.zeros(0)
    part = {
        "sizes": k_sizes,
        "corner_x": sx[kv],
        "corner_y": sy[kv],
        "corner_z": sz[kv],
        "corner_invw": sq[kv],
        "corner_color": vcol[kv],
        "corner_normal": n_eye[kv],
        "corner_vlight": vL[kv],
        "corner_vhalf": vH[kv],
        "flat_color": fcol,
        "depth": depth,
        "shading": np.full(keep.size, SHADING_CODES[obj.shading], dtype=np.uint8),
    }
    return _clip_guard(part, guard, obj.keep_polygons, stats, interp)


_CORNER_KEYS = ("corner_x", "corner_y", "corner_z", "corner_invw", "corner_color", "corner_normal", "corner_vlight",
                "corner_vhalf")
# what is affine in screen space whatever the interpolation: positions, window depth and 1/w
_SCREEN_AFFINE = ("corner_x", "corner_y", "corner_z", "corner_invw")
_PRIM_KEYS = ("flat_color", "depth", "shading")


def _clip_guard(part: dict, guard: float, keep_polygons: bool, stats: dict, interp: str = "affine") -> dict:
    """Clips the primitives of `part` that reach the guard band (a vertex with |x| or |y| at or
    beyond `guard`) to the band less a pixel, in screen space (pyharness/polygons.py: every
    attribute interpolated as the engine interpolates it, so the pieces draw what the whole
    primitive drew inside the band: with its screen position for `interp` affine; for
    perspective, weighted by 1/w as well, which is affine in screen space). The pieces stay in the primitive's place and share its flat colour
    and depth key; a clipped polygon is fan-triangulated (convex: the band is convex) unless the
    object keeps polygons and it has at most 16 vertices. `clipped_guard` counts the clipped
    primitives, `guard_extra` the primitives their pieces added."""
    sizes = part["sizes"].astype(np.int64)
    offs = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    x, y = part["corner_x"], part["corner_y"]
    far = (np.abs(x) >= guard) | (np.abs(y) >= guard)
    hit = _prim_any(far, offs)
    if not hit.any():
        return part
    g = guard - 1.0
    corners: list[np.ndarray] = []   # per output primitive: weights over its source corners
    src: list[int] = []
    new_rows: dict[str, list] = {k: [] for k in _CORNER_KEYS}
    clipped = added = dropped = 0
    for p in range(sizes.size):
        a, b = offs[p], offs[p + 1]
        if not hit[p]:
            for k in _CORNER_KEYS:
                new_rows[k].append(part[k][a:b])
            src.append(p)
            continue
        w = polygons.clip_box(x[a:b], y[a:b], g)
        if w.shape[0] < 3:
            dropped += 1
            continue
        clipped += 1
        m = w.shape[0]
        pieces = [np.arange(m)] if keep_polygons and m <= 16 else [np.array([0, k, k + 1]) for k in range(1, m - 1)]
        added += len(pieces) - 1
        q = part["corner_invw"][a:b]
        for pc in pieces:
            wq = w[pc] * q[None, :] if interp == "perspective" else None
            for k in _CORNER_KEYS:
                v = part[k][a:b]
                if wq is None or k in _SCREEN_AFFINE:
                    new_rows[k].append(np.tensordot(w[pc], v, axes=(1, 0)))
                else:
                    new_rows[k].append(np.tensordot(wq / wq.sum(axis=1, keepdims=True), v, axes=(1, 0)))
            src.append(p)
    stats["clipped_guard"] = stats.get("clipped_guard", 0) + clipped
    stats["guard_extra"] = stats.get("guard_extra", 0) + added
    stats["culled_outside"] += dropped
    out = {k: (np.concatenate(new_rows[k]) if new_rows[k] else part[k][:0]) for k in _CORNER_KEYS}
    srci = np.array(src, dtype=np.int64)
    out["sizes"] = np.array([len(r) for r in new_rows["corner_x"]], dtype=np.int64)
    for k in _PRIM_KEYS:
        out[k] = part[k][srci]
    return out


def _split_nonconvex(offs: np.ndarray, corners: np.ndarray, split: np.ndarray, positions: np.ndarray):
    """Triangulate the primitives marked ``split`` (mesh.triangulate: ear clipping in the face's
    plane where it is not convex), in place in primitive order."""
    keep_f = np.nonzero(~split)[0]
    split_f = np.nonzero(split)[0]
    k_offs, k_corner = _gather(offs, corners, keep_f)
    s_offs, s_corner = _gather(offs, corners, split_f)
    tris, tri_face = triangulate(s_offs, s_corner, positions)
    all_offs = np.concatenate([k_offs, k_offs[-1] + 3 * np.arange(1, len(tris) + 1)])
    all_corner = np.concatenate([k_corner, tris.reshape(-1)])
    key = np.concatenate([keep_f.astype(np.float64), split_f[tri_face] + 0.5])
    return _gather(all_offs, all_corner, np.argsort(key, kind="stable"))


def clip_polygon_near(eye: np.ndarray, near: float) -> tuple[np.ndarray, np.ndarray]:
    """Sutherland-Hodgman clipping of one polygon (eye-space vertices, in order) against the near
    plane z = -near, keeping the part beyond it (z <= -near).

    Returns ``(a, t)``: output vertex k is ``(1 - t[k]) * v[a[k]] + t[k] * v[(a[k] + 1) % n]``, so
    an input vertex kept as it is has t = 0 and an intersection with an edge has 0 < t < 1 (any
    attribute is interpolated with the same weights).  Fewer than 3 vertices: nothing is left.
    """
    z = np.asarray(eye, dtype=np.float64)[:, 2]
    n = z.size
    inside = z <= -near
    a_out: list[int] = []
    t_out: list[float] = []
    for i in range(n):
        j = (i + 1) % n
        if inside[i]:
            a_out.append(i)
            t_out.append(0.0)
        if inside[i] != inside[j]:
            a_out.append(i)
            t_out.append(float((-near - z[i]) / (z[j] - z[i])))
    return np.array(a_out, dtype=np.int64), np.array(t_out, dtype=np.float64)


def _clip_near(p_offs, corner_v, straddle, verts: dict, near: float, keep_polygons: bool, proj, width, height):
    """Clip the straddling primitives against the near plane and splice their pieces in place.

    ``verts`` holds per-vertex arrays (eye position, unit normal, colour, unit L and H per light).
    Returns (the new vertices' arrays, new offsets, new corners, the pre-clip primitive of each
    primitive, the number of primitives added by fan triangulation, the number clipped).  New vertices are numbered
    after the existing ones; position and colour are interpolated linearly in eye space, the
    normal and the light vectors too and then normalised.  A piece is a triangle (the clipped
    polygon fan-triangulated) unless ``keep_polygons``: then the clipped polygon stays whole if it
    is convex on screen.
    """
    V = verts["eye"].shape[0]
    new: dict[str, list] = {k: [] for k in verts}
    n_new = 0
    piece_corners: list[np.ndarray] = []
    piece_src: list[int] = []
    piece_rank: list[int] = []
    whole = np.ones(straddle.size, dtype=bool)  # primitives that stay as they are
    for p in np.nonzero(straddle)[0]:
        cv = corner_v[p_offs[p]:p_offs[p + 1]]
        idx, t = clip_polygon_near(verts["eye"][cv], near)
        if idx.size < 3:  # only a vertex or an edge lies on the plane: it stays whole (culled as in front)
            continue
        whole[p] = False
        ids = np.empty(idx.size, dtype=np.int64)
        for k, (i, tk) in enumerate(zip(idx, t)):
            if tk == 0.0:
                ids[k] = cv[i]
                continue
            va, vb = cv[i], cv[(i + 1) % cv.size]
            for key, arr in verts.items():
                x = (1.0 - tk) * arr[va] + tk * arr[vb]
                if key == "eye":
                    x[2] = -near  # exactly on the plane
                elif key == "normal":
                    x = _unit_rows(x[None, :])[0]
                elif key in ("vlight", "vhalf"):
                    x = _unit_rows(x, fallback=(0.0, 0.0, 0.0))
                new[key].append(x)
            ids[k] = V + n_new
            n_new += 1
        m = ids.size
        pieces = None
        if keep_polygons and m > 3:
            e = np.vstack([verts["eye"], np.array(new["eye"]).reshape(-1, 3)])[ids]
            ch = np.hstack([e, np.ones((m, 1))]) @ proj.T
            qx, qy, _ = viewport(ch[:, :3] / ch[:, 3:4], width, height)
            if _convex_mask(qx, qy, np.array([0, m], dtype=np.int64), np.arange(m))[0]:
                pieces = [ids]  # a kept polygon is split only if it is not convex on screen
        if pieces is None:
            pieces = [np.array([ids[0], ids[k], ids[k + 1]]) for k in range(1, m - 1)]
        for r, pc in enumerate(pieces, start=1):
            piece_corners.append(pc)
            piece_src.append(int(p))
            piece_rank.append(r)
    clipped = int((~whole).sum())
    extra = len(piece_corners) - clipped
    keep_p = np.nonzero(whole)[0]
    k_offs, k_corner = _gather(p_offs, corner_v, keep_p)
    sizes = np.array([pc.size for pc in piece_corners], dtype=np.int64)
    all_offs = np.concatenate([k_offs, k_offs[-1] + np.cumsum(sizes)]).astype(np.int64)
    all_corner = np.concatenate([k_corner] + piece_corners).astype(np.int64)
    src = np.concatenate([keep_p, np.array(piece_src, dtype=np.int64)])
    rank = np.concatenate([np.zeros(keep_p.size, np.int64), np.array(piece_rank, dtype=np.int64)])
    order = np.lexsort((rank, src))  # pieces in place of their primitive, in order
    o_offs, o_corner = _gather(all_offs, all_corner, order)
    res = {key: np.array(new[key], dtype=np.float64).reshape((n_new,) + arr.shape[1:]) for key, arr in verts.items()}
    return res, o_offs, o_corner, src[order], extra, clipped


def _gather(offsets: np.ndarray, corners: np.ndarray, sel: np.ndarray):
    """Select primitives ``sel`` (in that order) from (offsets, corners) -> (new offsets, new corners)."""
    sizes = np.diff(offsets)[sel]
    new = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    pos = np.repeat(offsets[:-1][sel], sizes) + (np.arange(new[-1]) - np.repeat(new[:-1], sizes))
    return new, corners[pos]


def guard_band(design: dict) -> float:
    """The guard band of a design point in pixels: a vertex with |x| or |y| at or beyond it is
    culled with its primitive.  It is the position format's range, 2^coord_int_bits, less one
    pixel so that rounding to subpixel codes cannot leave the format; "auto" position bits
    (the least the resolution allows) make it at least the screen again beyond its far edges."""
    from . import design as design_mod

    return 2.0 ** design_mod.coord_int_bits(design) - 1.0


def _prim_any(flags: np.ndarray, offsets: np.ndarray, corner_v: np.ndarray | None = None) -> np.ndarray:
    """(P,) any(flag) per primitive; flags per corner, or per vertex if corner_v given."""
    if corner_v is not None:
        flags = flags[corner_v]
    if offsets.size <= 1:
        return np.zeros(0, dtype=bool)
    return np.add.reduceat(flags.astype(np.int64), offsets[:-1]) > 0


def screen_primitives(scene, width: int | None = None, height: int | None = None,
                      guard: float | None = None, interp: str = "affine") -> ScreenPrims:
    """Build the engine's screen-space primitive stream for ``scene`` (a :class:`pyharness.scene.Scene`).

    ``width`` / ``height`` override the scene's image size (the aspect ratio
    follows the override).  ``guard`` is the guard band in pixels; by default
    the edge of the default design's position range at this size
    (:func:`guard_band`).  ``interp`` is the engine's interpolation (the design's field): the
    guard band's clipped vertices take their attributes as the engine would interpolate them.
    """
    width = int(scene.width if width is None else width)
    height = int(scene.height if height is None else height)
    if width <= 0 or height <= 0:
        raise ValueError(f"screen_primitives: width and height must be positive, got {width}x{height}")
    if guard is None:  # the default design's, at the largest frame it takes
        guard = guard_band({"width": min(width, 8192), "height": min(height, 8192)})
    cam = scene.camera
    view = look_at(cam.position, cam.target, cam.up)
    proj = projection_matrix(cam, width / height)
    stats = {"faces_in": 0, "culled_backface": 0, "culled_near": 0, "clipped_near": 0, "clip_extra": 0,
             "culled_outside": 0, "clipped_guard": 0, "guard_extra": 0, "prims_out": 0}
    parts = [
        _object_prims(i, obj, object_mesh(obj), view, proj, scene, width, height, float(guard), stats, interp)
        for i, obj in enumerate(scene.objects)
    ]
    if not parts:
        raise ValueError("screen_primitives: the scene has no objects")
    # material table: one entry per distinct material object, in object order
    materials, mat_of_obj = [], []
    for obj in scene.objects:
        idx = next((i for i, m in enumerate(materials) if m is obj.material), None)
        if idx is None:
            materials.append(obj.material)
            idx = len(materials) - 1
        mat_of_obj.append(idx)
    for part, m in zip(parts, mat_of_obj):
        part["material"] = np.full(part["sizes"].size, m, dtype=np.int32)
    L, H, C, varies = frame_lights(scene, view)
    amb_light = np.asarray(scene.ambient_light, dtype=np.float64)
    cat = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    sizes = cat["sizes"].astype(np.int64)
    offs = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    # painter's order: farthest first; stable so that ties keep stream order
    order = np.argsort(-cat["depth"], kind="stable")
    o_offs, sel = _gather(offs, np.arange(offs[-1], dtype=np.int64), order)
    stats["prims_out"] = int(order.size)
    return ScreenPrims(
        width=width,
        height=height,
        prim_offsets=o_offs,
        prim_shading=cat["shading"][order].astype(np.uint8),
        x=cat["corner_x"][sel].astype(np.float64),
        y=cat["corner_y"][sel].astype(np.float64),
        z=cat["corner_z"][sel].astype(np.float64),
        invw=cat["corner_invw"][sel].astype(np.float64),
        color=cat["corner_color"][sel].astype(np.float64).reshape(-1, 3),
        flat_color=cat["flat_color"][order].astype(np.float64).reshape(-1, 3),
        normal=cat["corner_normal"][sel].astype(np.float64).reshape(-1, 3),
        stats=stats,
        prim_material=cat["material"][order].astype(np.int32),
        mat_ambient=np.array([np.asarray(m.ambient, float) * amb_light for m in materials]).reshape(-1, 3),
        mat_diffuse=np.array([[np.asarray(m.diffuse, float) * c for c in C] for m in materials]).reshape(
            len(materials), len(C), 3),
        mat_specular=np.array([[np.asarray(m.specular, float) * c for c in C] for m in materials]).reshape(
            len(materials), len(C), 3),
        mat_shininess=np.array([float(m.shininess) for m in materials]),
        light_dir=L,
        light_half=H,
        light_interp=varies,
        vlight=cat["corner_vlight"][sel].astype(np.float64).reshape(-1, len(C), 3),
        vhalf=cat["corner_vhalf"][sel].astype(np.float64).reshape(-1, len(C), 3),
    )
