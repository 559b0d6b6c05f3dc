"""Error and cost figures of a rendered frame (the keys of metrics.json, docs/metrics.md).

Shading error is measured in output LSB on pixel channels covered by both the model and the
reference; pixels covered by only one of them are counted apart (coverage_mismatch_pixels).
Pixels where both drew but a different primitive won (primitive_mismatch_pixels, their largest
error visibility_max_abs_lsb) are kept out of the shading figures too when the chip has a depth
unit: there they are two surfaces within the z-buffer's precision of each other, which measures
the depth unit, not the shading. Without one the two draw in the same order, so such a pixel
is an error like any other and stays in.
The LSB figures compare the model's code with the correctly rounded reference code
round_half_even(clamp(ref, 0, 1) * (2^n - 1)); PSNR and the *_vs_exact figures compare with the
unrounded value clamp(ref, 0, 1) * (2^n - 1).
"""

from __future__ import annotations

import math

import numpy as np

CHIP_UNITS = ("setup", "recip", "edge_walk", "span_dda", "normalise", "shader", "power", "depth", "output")


def reference_codes(ref_rgb: np.ndarray, out_bits: int) -> tuple[np.ndarray, np.ndarray]:
    """(exact value in code units, correctly rounded code) of a reference image."""
    scale = float((1 << out_bits) - 1)
    exact = np.clip(ref_rgb, 0.0, 1.0) * scale
    return exact, np.rint(exact)  # rint rounds half to even


def shading_error(model_rgb, model_id, ref_rgb, ref_id, out_bits: int, depth_unit: bool = False) -> dict:
    covered_m, covered_r = model_id >= 0, ref_id >= 0
    drawn = covered_m & covered_r
    other = drawn & (model_id != ref_id)
    both = drawn & ~other if depth_unit else drawn
    exact, code = reference_codes(ref_rgb, out_bits)
    m = model_rgb[both].astype(np.float64)
    err = m - code[both]
    err_exact = m - exact[both]
    a = np.abs(err).astype(np.int64).ravel()
    n = a.size
    scale = float((1 << out_bits) - 1)
    out = {
        "pixels_covered": int(drawn.sum()),
        "coverage_mismatch_pixels": int((covered_m ^ covered_r).sum()),
        "primitive_mismatch_pixels": int(other.sum()),
        "visibility_max_abs_lsb": int(np.abs(model_rgb[other].astype(np.float64) - code[other]).max(initial=0)),
        "channels_measured": int(n),
    }
    if n == 0:
        out.update(max_abs_lsb=0, mean_abs_lsb=0.0, rms_lsb=0.0, psnr_db=None, exact_fraction=1.0,
                   within_1lsb_fraction=1.0, error_histogram=[], max_abs_lsb_vs_exact=0.0, rms_lsb_vs_exact=0.0,
                   mean_signed_lsb=0.0)
        return out
    mse_exact = float(np.mean(err_exact ** 2))
    out.update(
        max_abs_lsb=int(a.max()),
        mean_abs_lsb=float(a.mean()),
        rms_lsb=float(math.sqrt(np.mean(err ** 2))),
        mean_signed_lsb=float(err.mean()),
        exact_fraction=float(np.mean(a == 0)),
        within_1lsb_fraction=float(np.mean(a <= 1)),
        error_histogram=[int(c) for c in np.bincount(a)],
        max_abs_lsb_vs_exact=float(np.abs(err_exact).max()),
        rms_lsb_vs_exact=float(math.sqrt(mse_exact)),
        psnr_db=None if mse_exact == 0 else float(10.0 * math.log10(scale * scale / mse_exact)),
    )
    return out


def error_lsb_map(model_rgb, model_id, ref_rgb, ref_id, out_bits: int) -> np.ndarray:
    """Per pixel max |error| over channels in LSB; -1 where only one side covers the pixel,
    -2 where neither does."""
    _, code = reference_codes(ref_rgb, out_bits)
    e = np.abs(model_rgb.astype(np.float64) - code).max(axis=2).astype(np.int64)
    covered_m, covered_r = model_id >= 0, ref_id >= 0
    e[covered_m ^ covered_r] = -1
    e[~covered_m & ~covered_r] = -2
    return e


def flip_figures(model_rgb, ref_rgb, out_bits: int) -> dict:
    """FLIP (NVIDIA's perceptual difference, the flip-evaluator package, LDR: both images as
    displayed, in [0, 1]) of the model's frame against the reference's: its mean over the frame
    and its largest value. 0 is identical; the map is what a viewer at 67 pixels per degree
    would notice."""
    import flip_evaluator

    scale = float(2 ** out_bits - 1)
    test = np.ascontiguousarray(model_rgb, np.float32) / np.float32(scale)
    ref = np.ascontiguousarray(np.clip(ref_rgb, 0.0, 1.0), np.float32)
    fmap, mean, _ = flip_evaluator.evaluate(ref, test, "LDR", applyMagma=False)
    return {"flip_mean": round(float(mean), 6), "flip_max": round(float(np.max(fmap)), 6)}


def cost_figures(counters: dict, design: dict) -> dict:
    cycles = counters["cycles_total"]
    return {
        "pixels_shaded": counters["pixels_shaded"],
        "cycles_total": cycles,
        "cycles_by_unit": {u: counters["busy"][u] for u in CHIP_UNITS},
        "clock_mhz": design["clock_mhz"],
        "frame_time_ms": cycles / (design["clock_mhz"] * 1e3),
        "saturation_events": {u: counters["sat"][u] for u in ("input",) + CHIP_UNITS},
        "wrap_events": {u: counters["wrap"][u] for u in CHIP_UNITS},
        "primitives": {k: counters[k] for k in ("prims_in", "prims_drawn", "prims_degenerate")},
        "norm_degenerate_pixels": counters["norm_degenerate"],
        "scanlines": counters["scanlines"],
        "spans": counters["spans"],
    }


def area_figures(design_struct, stream) -> dict:
    """Area estimate (rtl_model/area.h) of the chip the stream needs, and which units it leaves out."""
    import ctypes

    from . import native

    L = native.lib()
    names = native.unit_names()
    by = np.zeros(len(names))
    omitted = (ctypes.c_char_p * len(names))()
    total = L.spanfx_area_estimate(design_struct, stream.c_view(), native.ptr(by), omitted)
    chip = [u for u in names if u != "input"]
    return {
        "area_ge": round(float(total), 1),
        "area_by_unit": {u: round(float(by[names.index(u)]), 1) for u in chip},
        "units_present": [u for u in chip if omitted[names.index(u)] is None],
        "units_omitted": {u: omitted[names.index(u)].decode() for u in chip if omitted[names.index(u)] is not None},
        "datapaths": datapaths(design_struct, stream),
    }


def datapaths(design_struct, stream) -> dict:
    """The widths the chip takes from the scene (rtl_model/presence.h), each with its reason."""
    import ctypes

    from . import design as design_mod
    from . import native

    out = (ctypes.c_int * 5)()
    native.lib().spanfx_chip_summary(design_struct, stream.c_view(), out)
    bits, ncol, grey, depth, overlap = list(out)
    d = design_mod.from_struct(design_struct)
    pos_why = (f"auto: the least with {d['width']}x{d['height']} <= 2^(bits-1), a guard band of one screen"
               if d["coord_int_bits"] == "auto" else "set by the design")
    if ncol == 1:
        col_why = "grey stream: every colour it carries has r = g = b"
    elif grey:
        col_why = "grey stream, three channels forced (force_rgb)"
    else:
        col_why = "the stream carries colours with r, g, b apart"
    mode = d["depth_test"]
    return {
        "position_bits": {"bits": bits, "why": pos_why},
        "color_channels": {"channels": ncol, "why": col_why},
        "depth": {"present": bool(depth), "depth_test": mode, "overlap": None if overlap < 0 else bool(overlap)},
    }
