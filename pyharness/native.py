"""ctypes binding of the C library (csrc/spanfx.h).

The library is found, in this order, at $SPANFX_LIB, at build/libspanfx.so of the checkout this
package lives in (what `make` builds), or inside the installed package (what `pip install .`
builds). Handles are per process and never pickled: a worker process simply imports this module.
Every C error becomes a SpanfxError carrying the C message.
"""

from __future__ import annotations

import ctypes
import os
from functools import lru_cache
from pathlib import Path

import numpy as np

_ERRLEN = 1024

# the scalar counters of spanfx_counters (rtl_model/counters.h), in order, after the per-unit arrays
COUNTER_FIELDS = ("cycles_total", "prims_in", "prims_drawn", "prims_degenerate", "scanlines", "spans",
                  "pixels_shaded", "norm_degenerate", "depth_failed")
_PKG = Path(__file__).resolve().parent


class SpanfxError(RuntimeError):
    """An error reported by the native library (bad design point, bad stream, ...)."""


def library_path() -> Path:
    env = os.environ.get("SPANFX_LIB")
    if env:
        return Path(env)
    for cand in (_PKG.parent / "build" / "libspanfx.so", _PKG / "libspanfx.so"):
        if cand.is_file():
            return cand
    raise SpanfxError(
        "native library not found: run `make lib` in the checkout (build/libspanfx.so), "
        "install the package with `pip install .`, or set SPANFX_LIB"
    )


class Stream(ctypes.Structure):
    """Mirror of spanfx_stream (rtl_model/engine.h)."""

    _fields_ = [
        ("n_prims", ctypes.c_int64),
        ("n_verts", ctypes.c_int64),
        ("prim_offsets", ctypes.c_void_p),
        ("prim_shading", ctypes.c_void_p),
        ("xq", ctypes.c_void_p),
        ("yq", ctypes.c_void_p),
        ("color_q", ctypes.c_void_p),
        ("flat_q", ctypes.c_void_p),
        ("normal_q", ctypes.c_void_p),
        ("prim_material", ctypes.c_void_p),
        ("n_materials", ctypes.c_int64),
        ("n_lights", ctypes.c_int64),
        ("mat_ambient_q", ctypes.c_void_p),
        ("mat_diffuse_q", ctypes.c_void_p),
        ("mat_specular_q", ctypes.c_void_p),
        ("mat_shininess", ctypes.c_void_p),
        ("light_q", ctypes.c_void_p),
        ("half_q", ctypes.c_void_p),
        ("light_interp", ctypes.c_void_p),
        ("vlight_q", ctypes.c_void_p),
        ("vhalf_q", ctypes.c_void_p),
        ("zq", ctypes.c_void_p),
        ("invw_q", ctypes.c_void_p),
    ]


class StreamFloat(ctypes.Structure):
    """Mirror of spanfx_stream_float (csrc/spanfx.h)."""

    _fields_ = [(name, ctypes.c_void_p) for name in
                ("color", "flat", "normal", "mat_ambient", "mat_diffuse", "mat_specular", "light", "half",
                 "vlight", "vhalf", "z", "invw")]


class ReferenceInfo(ctypes.Structure):
    """Mirror of spanfx_reference_info (csrc/spanfx.h)."""

    _fields_ = [("shade", ctypes.c_void_p), ("depth", ctypes.c_int)]


# boundary formats of spanfx_quantize
FMT_POSITION, FMT_COLOR, FMT_NORMAL, FMT_UNIT, FMT_DEPTH, FMT_INVW = 0, 1, 2, 3, 4, 5


@lru_cache(maxsize=1)
def lib() -> ctypes.CDLL:
    return load(library_path())


def load(path: str | Path) -> ctypes.CDLL:
    """A build of the library at `path` with every signature declared and its ABI checked: lib()
    for the package's own, or a variant the Makefile builds (build/libspanfx_nocount.so without
    counters, build/libspanfx_native.so for this CPU), which take the same arguments."""
    L = ctypes.CDLL(str(path))
    p, i, i64, d, sz = ctypes.c_void_p, ctypes.c_int, ctypes.c_int64, ctypes.c_double, ctypes.c_size_t
    cp = ctypes.c_char_p
    sigs = {
        "spanfx_version": (cp, []),
        "spanfx_design_size": (sz, []),
        "spanfx_design_default": (None, [p]),
        "spanfx_design_field_count": (i, []),
        "spanfx_design_field_info": (
            i,
            [i, ctypes.POINTER(cp), ctypes.POINTER(i), ctypes.POINTER(d), ctypes.POINTER(d),
             ctypes.POINTER(cp), ctypes.POINTER(cp)],
        ),
        "spanfx_design_set": (i, [p, cp, d, p, sz]),
        "spanfx_design_get": (i, [p, cp, ctypes.POINTER(d), p, sz]),
        "spanfx_design_validate": (i, [p, p, sz]),
        "spanfx_coord_int_bits": (i, [p]),
        "spanfx_depth_bits": (i, [p]),
        "spanfx_counters_size": (sz, []),
        "spanfx_unit_count": (i, []),
        "spanfx_unit_name": (cp, [i]),
        "spanfx_quantize": (i, [p, i, i64, i, p, p, p, cp, p, sz]),
        "spanfx_quantize_format": (i, [p, i, p, p, sz]),
        "spanfx_render": (i, [p, ctypes.POINTER(Stream), p, p, p, p, sz]),
        "spanfx_reference": (i, [p, ctypes.POINTER(Stream), ctypes.POINTER(StreamFloat), p, p, p, sz]),
        "spanfx_reference_aux": (i, [p, ctypes.POINTER(Stream), ctypes.POINTER(StreamFloat), p, p,
                                     ctypes.POINTER(ReferenceInfo), p, sz]),
        "spanfx_render_events": (i, [p, ctypes.POINTER(Stream), p, p, p, p, p, sz]),
        "spanfx_render_threads": (i, [p, ctypes.POINTER(Stream), p, p, p, p, i, p, sz]),
        "spanfx_span_kernel": (i, []),
        "spanfx_stage_kernels": (i, []),
        "spanfx_polygons_convex": (None, [i64, p, p, p, p]),
        "spanfx_render_traced": (i, [p, ctypes.POINTER(Stream), p, p, p, p, sz]),
        "spanfx_unit_table": (i64, [p, i, i, p, i64, p, sz]),
        "spanfx_unit_timing": (None, [p, ctypes.POINTER(Stream), p]),
        "spanfx_normalise": (i, [p, i64, p, p, p, p, sz]),
        "spanfx_persp": (i, [p, i64, i, p, p, p, p, p, p, sz]),
        "spanfx_normaliser_cost": (i, [p, ctypes.POINTER(i), ctypes.POINTER(i), ctypes.POINTER(i64), p, sz]),
        "spanfx_power": (i, [p, i, i64, p, p, p, sz]),
        "spanfx_vectors_write": (i, [p, ctypes.POINTER(Stream), cp, ctypes.c_uint64, i, p, i, p, sz]),
        "spanfx_area_estimate": (d, [p, ctypes.POINTER(Stream), p, p]),
        "spanfx_frame_errors": (i, [i64, p, p, p, p, i, i, d, p, p, ctypes.POINTER(FrameErrorFigures), p, sz]),
        "spanfx_chip_summary": (None, [p, ctypes.POINTER(Stream), p]),
        "spanfx_chip_units": (None, [p, ctypes.POINTER(Stream), p]),
        "spanfx_area_of_chip": (d, [p, p, p, p]),
        "spanfx_area_parts_of_chip": (i, [p, p, p, p]),
        "spanfx_component_ge_of": (d, [i, i, i, i]),
        "spanfx_part_is_array": (i, [i]),
        "spanfx_coord_int_bits": (i, [p]),
        "spanfx_vector_file_count": (i, []),
        "spanfx_vector_file_info": (i, [p, i, ctypes.POINTER(cp), ctypes.POINTER(cp), ctypes.POINTER(cp),
                                        ctypes.POINTER(i), ctypes.POINTER(i), ctypes.POINTER(i)]),
        "spanfx_vector_field_info": (i, [p, i, i, ctypes.POINTER(cp), ctypes.POINTER(i), ctypes.POINTER(i), p, sz]),
    }
    for name, (res, args) in sigs.items():
        f = getattr(L, name)
        f.restype = res
        f.argtypes = args
    n_units = L.spanfx_unit_count()
    expect = 8 * (3 * n_units + len(COUNTER_FIELDS))
    if L.spanfx_counters_size() != expect:
        raise SpanfxError(f"native library ABI mismatch: counters are {L.spanfx_counters_size()} bytes, expected {expect}")
    return L


class FrameErrorFigures(ctypes.Structure):
    """Mirror of spanfx_frame_error_figures (csrc/spanfx.h)."""

    _fields_ = [(n, ctypes.c_int64) for n in ("pixels_covered", "coverage_mismatch", "primitive_mismatch",
                                              "visibility_max", "channels_measured", "sum_err", "sum_err2",
                                              "hist_len", "n_over")] + [("sum_exact2", ctypes.c_double),
                                                                        ("max_exact", ctypes.c_double)]


ERROR_HIST = 65536


def errbuf() -> ctypes.Array:
    return ctypes.create_string_buffer(_ERRLEN)


def check(status: int, err: ctypes.Array, what: str) -> None:
    if status != 0:
        raise SpanfxError(f"{what}: {err.value.decode(errors='replace')}")


def ptr(a: np.ndarray) -> int:
    """Address of a C-contiguous array (the caller keeps the array alive)."""
    if not a.flags.c_contiguous:
        raise ValueError("array must be C-contiguous")
    return a.ctypes.data


def unit_names() -> list[str]:
    L = lib()
    return [L.spanfx_unit_name(k).decode() for k in range(L.spanfx_unit_count())]


def counters_to_dict(raw: np.ndarray) -> dict:
    """Decodes a spanfx_counters buffer (uint64 array) into named figures."""
    names = unit_names()
    n = len(names)
    busy, sat, wrap = raw[:n], raw[n : 2 * n], raw[2 * n : 3 * n]
    rest = raw[3 * n :]
    out = {k: int(v) for k, v in zip(COUNTER_FIELDS, rest)}
    out["busy"] = {u: int(v) for u, v in zip(names, busy)}
    out["sat"] = {u: int(v) for u, v in zip(names, sat)}
    out["wrap"] = {u: int(v) for u, v in zip(names, wrap)}
    return out


def new_counters() -> np.ndarray:
    L = lib()
    return np.zeros(L.spanfx_counters_size() // 8, dtype=np.uint64)
