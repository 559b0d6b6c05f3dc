"""The engine input stream: screen-space primitives in float and in fixed point.

This is the hardware boundary (docs/stream.md documents every array). The float side is what
the geometry stage computed; the code side is its quantisation to the design's boundary
formats, done by the C library's host-side quantiser so that the rounding is the model's own.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import design as design_mod
from . import native, polygons
from .geometry import ScreenPrims
from .outset import file_mode

STREAM_FORMAT_VERSION = 2
MAX_SHININESS = 2048

# float arrays, their code arrays and boundary formats
_QUANTISED = (
    ("x", "xq", native.FMT_POSITION),
    ("y", "yq", native.FMT_POSITION),
    ("color", "color_q", native.FMT_COLOR),
    ("flat_color", "flat_q", native.FMT_COLOR),
    ("normal", "normal_q", native.FMT_NORMAL),
    ("mat_ambient", "mat_ambient_q", native.FMT_COLOR),
    ("mat_diffuse", "mat_diffuse_q", native.FMT_COLOR),
    ("mat_specular", "mat_specular_q", native.FMT_COLOR),
    ("light_dir", "light_q", native.FMT_UNIT),
    ("light_half", "half_q", native.FMT_UNIT),
    ("vlight", "vlight_q", native.FMT_NORMAL),
    ("vhalf", "vhalf_q", native.FMT_NORMAL),
    ("z", "zq", native.FMT_DEPTH),
)
ARRAYS = ("prim_offsets", "prim_shading", "prim_material", "mat_shininess", "light_interp", "invw", "invw_q") + tuple(
    a for pair in _QUANTISED for a in pair[:2])


@dataclass
class EngineStream:
    width: int
    height: int
    arrays: dict                       # every array of docs/stream.md, C-contiguous
    formats: dict = field(default_factory=dict)
    input_saturations: int = 0
    polygons_split: int = 0            # kept polygons triangulated because their codes are not convex
    # set by quantise from a memo: streams of one source come from the same primitives and
    # position codes, so every array but the other formats' codes is equal in them; else None
    source: tuple | None = None

    def __getattr__(self, name):
        try:
            return self.__dict__["arrays"][name]
        except KeyError:
            raise AttributeError(name) from None

    @property
    def n_prims(self) -> int:
        return int(self.arrays["prim_offsets"].size - 1)

    @property
    def n_verts(self) -> int:
        return int(self.arrays["x"].size)

    def c_view(self) -> native.Stream:
        """The ctypes view of the code side; valid while this object lives."""
        a, P = self.arrays, native.ptr
        return native.Stream(self.n_prims, self.n_verts, P(a["prim_offsets"]), P(a["prim_shading"]), P(a["xq"]),
                             P(a["yq"]), P(a["color_q"]), P(a["flat_q"]), P(a["normal_q"]), P(a["prim_material"]),
                             a["mat_ambient"].shape[0], a["light_dir"].shape[0], P(a["mat_ambient_q"]),
                             P(a["mat_diffuse_q"]), P(a["mat_specular_q"]), P(a["mat_shininess"]), P(a["light_q"]),
                             P(a["half_q"]), P(a["light_interp"]), P(a["vlight_q"]), P(a["vhalf_q"]), P(a["zq"]),
                             P(a["invw_q"]))

    def c_float_view(self) -> native.StreamFloat:
        a, P = self.arrays, native.ptr
        return native.StreamFloat(P(a["color"]), P(a["flat_color"]), P(a["normal"]), P(a["mat_ambient"]),
                                  P(a["mat_diffuse"]), P(a["mat_specular"]), P(a["light_dir"]), P(a["light_half"]),
                                  P(a["vlight"]), P(a["vhalf"]), P(a["z"]), P(a["invw"]))

    def save_npz(self, path: str | Path) -> None:
        arrays = dict(self.arrays)
        meta = {"format_version": STREAM_FORMAT_VERSION, "width": self.width, "height": self.height, **self.formats}
        for k, v in meta.items():
            arrays[f"meta_{k}"] = np.asarray(v)
        atomic_write(path, lambda f: np.savez_compressed(f, **arrays))


def _positions(design_struct, prims: ScreenPrims) -> tuple[np.ndarray, np.ndarray]:
    L = native.lib()
    err = native.errbuf()
    out = []
    sat = np.zeros(1, np.uint64)
    for src in ("x", "y"):
        v = np.ascontiguousarray(np.asarray(getattr(prims, src), dtype=np.float64).reshape(-1))
        q = np.empty(v.shape, np.int64)
        native.check(L.spanfx_quantize(design_struct, native.FMT_POSITION, v.size, 1, native.ptr(v), native.ptr(q),
                                       native.ptr(sat), src.encode(), err, len(err)), err, "engine boundary")
        out.append(q)
    return out[0], out[1]


def triangulate_nonconvex(design_struct, prims: ScreenPrims) -> tuple[ScreenPrims, int]:
    """The primitives with every polygon the engine would refuse on its position codes
    (spanfx_polygons_convex: not convex there, or more than 16 vertices) replaced, in its
    place, by the triangles of its ear clipping on those codes (pyharness/polygons.py).
    Convexity is decided once, on the positions the engine sees: a polygon convex in float can
    turn after rounding, and its fan need not stay inside it. Returns the primitives and how
    many polygons were split."""
    offs = np.ascontiguousarray(prims.prim_offsets, np.int64)
    P = offs.size - 1
    if P == 0 or not np.any(np.diff(offs) > 3):
        return prims, 0
    xq, yq = _positions(design_struct, prims)
    ok = np.empty(P, np.uint8)
    native.lib().spanfx_polygons_convex(P, native.ptr(offs), native.ptr(xq), native.ptr(yq), native.ptr(ok))
    bad = np.nonzero(ok == 0)[0]
    if bad.size == 0:
        return prims, 0
    src_prim, corners = [], []
    for p in range(P):
        a, b = int(offs[p]), int(offs[p + 1])
        if ok[p]:
            src_prim.append(p)
            corners.append(np.arange(a, b))
            continue
        for t in polygons.ear_clip(xq[a:b], yq[a:b]):
            src_prim.append(p)
            corners.append(a + np.array(t))
    sp = np.array(src_prim, np.int64)
    cv = np.concatenate(corners).astype(np.int64)
    new_offs = np.concatenate([[0], np.cumsum([c.size for c in corners])]).astype(np.int64)
    V = int(offs[-1])
    per_vertex = lambda a: np.asarray(a)[cv] if np.asarray(a).shape[:1] == (V,) else a
    out = ScreenPrims(
        width=prims.width, height=prims.height, prim_offsets=new_offs,
        prim_shading=np.asarray(prims.prim_shading)[sp], x=per_vertex(prims.x), y=per_vertex(prims.y),
        z=per_vertex(prims.z), color=per_vertex(prims.color), flat_color=np.asarray(prims.flat_color)[sp],
        normal=per_vertex(prims.normal), stats=dict(prims.stats),
        prim_material=np.asarray(prims.prim_material)[sp] if np.asarray(prims.prim_material).size == P
        else prims.prim_material,
        mat_ambient=prims.mat_ambient, mat_diffuse=prims.mat_diffuse, mat_specular=prims.mat_specular,
        mat_shininess=prims.mat_shininess, light_dir=prims.light_dir, light_half=prims.light_half,
        light_interp=prims.light_interp, vlight=per_vertex(prims.vlight), vhalf=per_vertex(prims.vhalf),
        invw=per_vertex(prims.invw))
    return out, int(bad.size)


def invw_normalised(invw: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Each vertex's 1/w over the largest of its primitive's (its nearest vertex has 1): the
    engine divides a/w by 1/w, which any common scale leaves alone, and so q stays in (0, 1]
    however deep the scene (rtl_model/persp.h). A NaN stays one, for the quantiser to name."""
    if invw.size == 0:
        return invw.copy()
    top = np.maximum.reduceat(invw, offsets[:-1]) if offsets.size > 1 else np.ones(0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.ascontiguousarray(invw / np.repeat(top, np.diff(offsets)))


MEMO_ENTRIES = 256  # a memo's arrays: the bench's sweep space needs a few dozen per scene


def quantize_format(design_struct, fmt: int) -> tuple:
    """(signed, int bits, frac bits, rounding) of boundary format fmt under the design, as
    spanfx_quantize takes them: its codes are a function of these and the values alone."""
    out = np.zeros(4, np.int32)
    err = native.errbuf()
    native.check(native.lib().spanfx_quantize_format(design_struct, fmt, native.ptr(out), err, len(err)), err,
                 "engine boundary")
    return (fmt, *(int(v) for v in out))


def quantise(design: dict, prims: ScreenPrims, design_struct, memo: dict | None = None) -> EngineStream:
    """Quantises the float primitives to the design's boundary formats (C quantiser), after
    triangulating the polygons the engine would refuse on their codes (triangulate_nonconvex).

    `memo`: a dict the caller keeps across designs (FrameCache). Each array's codes, and the
    triangulation, are kept in it by the primitives and the format (quantize_format) they came
    from, so a design with the same format gets the same codes without quantising again. Every
    array of a stream built with a memo is read-only: they are shared by later streams."""
    source = None
    if memo is not None:
        pos = quantize_format(design_struct, native.FMT_POSITION)
        source = (id(prims), pos)
        hit = memo.get(("tri",) + source)
        if hit is None:
            # the entry holds the input primitives: their id stays theirs while keys name it
            hit = (prims, *triangulate_nonconvex(design_struct, prims))
            design_mod.memo_put(memo, ("tri",) + source, hit, MEMO_ENTRIES)
        src_prims, prims, split = hit
    else:
        prims, split = triangulate_nonconvex(design_struct, prims)
    L = native.lib()
    P = int(prims.prim_offsets.size - 1)
    V = int(prims.x.size)
    M = int(np.asarray(prims.mat_ambient).reshape(-1, 3).shape[0])
    K = int(np.asarray(prims.light_dir).reshape(-1, 3).shape[0])
    f64 = lambda a, shape: np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(shape))
    a = {
        "prim_offsets": np.ascontiguousarray(prims.prim_offsets, np.int64),
        "prim_shading": np.ascontiguousarray(prims.prim_shading, np.uint8),
        "prim_material": np.ascontiguousarray(prims.prim_material if prims.prim_material.size == P
                                              else np.zeros(P), np.int32),
        "x": f64(prims.x, V), "y": f64(prims.y, V), "z": f64(prims.z, V),
        "color": f64(prims.color, (V, 3)), "flat_color": f64(prims.flat_color, (P, 3)),
        "normal": f64(prims.normal, (V, 3)),
        "mat_ambient": f64(prims.mat_ambient, (M, 3)), "mat_diffuse": f64(prims.mat_diffuse, (M, K, 3)),
        "mat_specular": f64(prims.mat_specular, (M, K, 3)),
        "light_dir": f64(prims.light_dir, (K, 3)), "light_half": f64(prims.light_half, (K, 3)),
        "light_interp": np.ascontiguousarray(np.asarray(prims.light_interp, bool).reshape(-1)[:K] if
                                             np.asarray(prims.light_interp).size == K else np.zeros(K), np.uint8),
        "vlight": f64(prims.vlight if np.asarray(prims.vlight).size == V * K * 3 else np.zeros((V, K, 3)), (V, K, 3)),
        "vhalf": f64(prims.vhalf if np.asarray(prims.vhalf).size == V * K * 3 else np.zeros((V, K, 3)), (V, K, 3)),
    }
    invw = np.asarray(prims.invw, dtype=np.float64).reshape(-1)
    a["invw"] = f64(invw if invw.size == V else np.ones(V), V)
    shin = np.asarray(prims.mat_shininess, dtype=np.float64).reshape(M)
    bad = np.nonzero(~np.isfinite(shin) | (np.rint(shin) < 1) | (np.rint(shin) > MAX_SHININESS))[0]
    if bad.size:
        raise native.SpanfxError(f"engine boundary: material {bad[0]} has shininess {shin[bad[0]]}; "
                                 f"the power unit takes 1 to {MAX_SHININESS}")
    a["mat_shininess"] = np.ascontiguousarray(np.rint(shin), np.int32)
    err = native.errbuf()
    # each float array to its codes; 1/w over its primitive's largest (invw_normalised)
    saturations = 0
    fmts = {}
    for src, dst, fmt in _QUANTISED + (("invw", "invw_q", native.FMT_INVW),):
        key = None
        if memo is not None:
            if fmt not in fmts:
                fmts[fmt] = quantize_format(design_struct, fmt)
            key = ("codes", *source, src, fmts[fmt])
            hit = memo.get(key)
            if hit is not None:
                a[dst], n = hit[1], hit[2]
                saturations += n
                continue
        v = invw_normalised(a["invw"], a["prim_offsets"]) if src == "invw" else a[src]
        out = np.empty(v.shape, np.int64)
        sat = np.zeros(1, np.uint64)
        cols = v.shape[-1] if v.ndim > 1 else 1
        native.check(L.spanfx_quantize(design_struct, fmt, v.size, cols, native.ptr(v), native.ptr(out),
                                       native.ptr(sat), src.encode(), err, len(err)), err, "engine boundary")
        a[dst] = out
        saturations += int(sat[0])
        if key is not None:
            out.flags.writeable = False
            design_mod.memo_put(memo, key, (src_prims, out, int(sat[0])), MEMO_ENTRIES)
    if memo is not None:
        for v in a.values():
            v.flags.writeable = False
    formats = {
        "position_format": f"sQ{design_mod.coord_int_bits(design)}.{design['subpixel_bits']}",
        "color_format": f"uQ{design['color_int_bits']}.{design['color_frac_bits']}",
        "normal_format": f"sQ1.{design['normal_frac_bits']}",
        "unit_format": f"sQ1.{design['unit_frac_bits']}",
        "position_round": design["pos_round"],
        "color_round": design["color_round"],
    }
    if design.get("interp") == "perspective":
        formats["invw_format"] = f"uQ1.{design['persp_frac_bits']}"
    return EngineStream(prims.width, prims.height, a, formats, saturations, split, source)


def atomic_write(path: str | Path, write) -> None:
    """Calls write(file object) on a temporary file beside path, then renames it into place:
    an interrupted run leaves the old file or the new one, never half of one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.chmod(tmp, file_mode())  # the mode the umask gives, not mkstemp's 0600
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
