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

from . import native
from .geometry import ScreenPrims

STREAM_FORMAT_VERSION = 1


@dataclass
class EngineStream:
    width: int
    height: int
    prim_offsets: np.ndarray   # (P+1,) int64
    prim_shading: np.ndarray   # (P,) uint8
    x: np.ndarray              # (V,) float64 pixels
    y: np.ndarray              # (V,) float64 pixels
    z: np.ndarray              # (V,) float64 window depth
    color: np.ndarray          # (V,3) float64
    flat_color: np.ndarray     # (P,3) float64
    normal: np.ndarray         # (V,3) float64
    xq: np.ndarray             # (V,) int64 sQ(coord_int_bits).(subpixel_bits)
    yq: np.ndarray             # (V,) int64
    color_q: np.ndarray        # (V,3) int64 uQ(color_int_bits).(color_frac_bits)
    flat_q: np.ndarray         # (P,3) int64
    formats: dict = field(default_factory=dict)
    input_saturations: int = 0

    @property
    def n_prims(self) -> int:
        return int(self.prim_offsets.size - 1)

    @property
    def n_verts(self) -> int:
        return int(self.x.size)

    def c_view(self) -> native.Stream:
        """The ctypes view of the code side; valid while this object lives."""
        return native.Stream(self.n_prims, self.n_verts, native.ptr(self.prim_offsets), native.ptr(self.prim_shading),
                             native.ptr(self.xq), native.ptr(self.yq), native.ptr(self.color_q),
                             native.ptr(self.flat_q))

    def save_npz(self, path: str | Path) -> None:
        arrays = {k: getattr(self, k) for k in ("prim_offsets", "prim_shading", "x", "y", "z", "color", "flat_color",
                                                  "normal", "xq", "yq", "color_q", "flat_q")}
        meta = {"format_version": STREAM_FORMAT_VERSION, "width": self.width, "height": self.height, **self.formats}
        for k, v in meta.items():
            arrays[f"meta_{k}"] = np.asarray(v)
        atomic_write(path, lambda f: np.savez_compressed(f, **arrays))


def quantise(design: dict, prims: ScreenPrims, design_struct) -> EngineStream:
    """Quantises the float primitives to the design's boundary formats (C quantiser)."""
    L = native.lib()
    P = int(prims.prim_offsets.size - 1)
    V = int(prims.x.size)
    c64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)
    x, y, color, flat = c64(prims.x), c64(prims.y), c64(prims.color.reshape(V, 3)), c64(prims.flat_color.reshape(P, 3))
    xq, yq = np.empty(V, np.int64), np.empty(V, np.int64)
    color_q, flat_q = np.empty((V, 3), np.int64), np.empty((P, 3), np.int64)
    sat = np.zeros(1, np.uint64)
    err = native.errbuf()
    native.check(
        L.spanfx_quantize_stream(design_struct, P, V, native.ptr(x), native.ptr(y), native.ptr(color), native.ptr(flat),
                                 native.ptr(xq), native.ptr(yq), native.ptr(color_q), native.ptr(flat_q),
                                 native.ptr(sat), err, len(err)),
        err, "engine boundary")
    formats = {
        "position_format": f"sQ{design['coord_int_bits']}.{design['subpixel_bits']}",
        "color_format": f"uQ{design['color_int_bits']}.{design['color_frac_bits']}",
        "position_round": design["pos_round"],
        "color_round": design["color_round"],
    }
    return EngineStream(prims.width, prims.height, np.ascontiguousarray(prims.prim_offsets, np.int64),
                        np.ascontiguousarray(prims.prim_shading, np.uint8), x, y, c64(prims.z), color, flat,
                        c64(prims.normal.reshape(V, 3)), xq, yq, color_q, flat_q, formats, int(sat[0]))


def atomic_write(path: str | Path, write) -> None:
    """Calls write(file object) on a temporary file beside path, then renames it into place:
    an interrupted run leaves the old file or the new one, never half of one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
