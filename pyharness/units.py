"""Single hardware units of the model driven from numpy: the normaliser and the specular
power unit, with their costs. Used by `spanfx normtable` and the tests."""

from __future__ import annotations

import ctypes

import numpy as np

from . import design as design_mod
from . import native


def normalise(design: dict, normals: np.ndarray) -> tuple[np.ndarray, int]:
    """Normalises (n, 3) float normals through the model's normaliser: the input is rounded to
    the normal accumulator format sQ1.(normal_dda_frac_bits), the output decoded from
    sQ1.(unit_frac_bits). Returns (unit vectors as floats, number of degenerate inputs)."""
    ds = design_mod.to_struct(design)
    f_in, f_out = design["normal_dda_frac_bits"], design["unit_frac_bits"]
    codes = np.ascontiguousarray(np.rint(np.asarray(normals, np.float64).reshape(-1, 3) * 2.0 ** f_in), np.int64)
    out = np.empty_like(codes)
    deg = np.zeros(1, np.uint64)
    err = native.errbuf()
    native.check(native.lib().spanfx_normalise(ds, codes.shape[0], native.ptr(codes), native.ptr(out),
                                               native.ptr(deg), err, len(err)), err, "normaliser")
    return out / 2.0 ** f_out, int(deg[0])


def persp_span(design: dict, a0: np.ndarray, a1: np.ndarray, q0: float, q1: float, n: int):
    """One span of n pixels through the model's perspective divider (rtl_model/persp.h): the
    attributes a0 -> a1 (C,) at 1/w q0 -> q1, premultiplied and stepped in the colour accumulators
    as setup and the span DDA would (start and step rounded to nearest). Returns (a (C, n) as
    floats, saturations, busy cycles, pipeline depth)."""
    ds = design_mod.to_struct(design)
    f = design["dda_frac_bits"]
    a0, a1 = np.atleast_1d(np.asarray(a0, np.float64)), np.atleast_1d(np.asarray(a1, np.float64))
    s = np.concatenate([a0 * q0, [q0]]) * 2.0 ** f
    e = np.concatenate([a1 * q1, [q1]]) * 2.0 ** f
    start = np.ascontiguousarray(np.rint(s), np.int64)
    step = np.ascontiguousarray(np.rint((e - s) / max(n - 1, 1)), np.int64)
    out = np.empty((a0.size, n), np.int64)
    sat, cyc = np.zeros(1, np.uint64), np.zeros(2, np.uint64)
    err = native.errbuf()
    native.check(native.lib().spanfx_persp(ds, int(n), int(a0.size), native.ptr(start), native.ptr(step),
                                           native.ptr(out), native.ptr(sat), native.ptr(cyc), err, len(err)),
                 err, "perspective divider")
    return out / 2.0 ** f, int(sat[0]), int(cyc[0]), int(cyc[1])


def normaliser_cost(design: dict) -> dict:
    ds = design_mod.to_struct(design)
    pipe, it, rom = ctypes.c_int(), ctypes.c_int(), ctypes.c_int64()
    err = native.errbuf()
    native.check(native.lib().spanfx_normaliser_cost(ds, ctypes.byref(pipe), ctypes.byref(it), ctypes.byref(rom),
                                                     err, len(err)), err, "normaliser")
    return {"cycles_pipelined": pipe.value, "cycles_iterative": it.value, "rom_bits": rom.value}


def power(design: dict, shininess: int, x: np.ndarray) -> np.ndarray:
    """x^n through the model's power unit for float x in [0, 1] (rounded to uQ1.power_frac_bits)."""
    ds = design_mod.to_struct(design)
    f = design["power_frac_bits"]
    codes = np.ascontiguousarray(np.rint(np.clip(np.asarray(x, np.float64), 0.0, 1.0) * 2.0 ** f), np.int64)
    out = np.empty_like(codes)
    err = native.errbuf()
    native.check(native.lib().spanfx_power(ds, int(shininess), codes.size, native.ptr(codes), native.ptr(out), err,
                                           len(err)), err, "power unit")
    return out / 2.0 ** f
