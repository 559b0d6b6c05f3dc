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

CHIP_UNITS = ("setup", "recip", "edge_walk", "span_dda", "normalise", "shader", "power", "depth", "output", "persp")


def reference_codes(ref_rgb: np.ndarray, out_bits: int) -> tuple[np.ndarray, np.ndarray]:
    """(exact value in code units, correctly rounded code) of a reference image."""
    scale = float((1 << out_bits) - 1)
    exact = np.clip(ref_rgb, 0.0, 1.0)
    exact *= scale
    return exact, np.rint(exact)  # rint rounds half to even


def frame_errors(model_rgb, model_id, ref_rgb, ref_id, out_bits: int, depth_unit: bool = False,
                 over_lsb: float = math.inf) -> tuple[dict, np.ndarray]:
    """The shading-error figures (the module's docstring), and the flat indices of the pixels
    both drew with the same primitive whose largest channel error exceeds over_lsb (what a bound
    of at least over_lsb needs to look at). One pass in C (csrc/metrics.c)."""
    from . import native

    m = np.ascontiguousarray(model_rgb, np.uint16)
    mi = np.ascontiguousarray(model_id, np.int32)
    r = np.ascontiguousarray(ref_rgb, np.float64)
    ri = np.ascontiguousarray(ref_id, np.int32)
    n_pix = mi.size
    if m.size != 3 * n_pix or r.size != 3 * n_pix or ri.size != n_pix:
        raise ValueError("frame errors: the model's and the reference's images differ in size")
    hist = np.empty(native.ERROR_HIST, np.int64)
    over = np.empty(n_pix if math.isfinite(over_lsb) else 0, np.int64)
    st = native.FrameErrorFigures()
    err = native.errbuf()
    native.check(native.lib().spanfx_frame_errors(
        n_pix, native.ptr(m), native.ptr(mi), native.ptr(r), native.ptr(ri), int(out_bits), int(bool(depth_unit)),
        float(over_lsb) if math.isfinite(over_lsb) else 1e300, native.ptr(hist), over.ctypes.data, st, err,
        len(err)), err, "metrics")
    n = int(st.channels_measured)
    scale = float((1 << out_bits) - 1)
    out = {
        "pixels_covered": int(st.pixels_covered),
        "coverage_mismatch_pixels": int(st.coverage_mismatch),
        "primitive_mismatch_pixels": int(st.primitive_mismatch),
        "visibility_max_abs_lsb": int(st.visibility_max),
        "channels_measured": n,
    }
    if n == 0:
        out.update(max_abs_lsb=0, mean_abs_lsb=0.0, rms_lsb=0.0, psnr_db=None, exact_fraction=1.0,
                   within_1lsb_fraction=1.0, error_histogram=[], max_abs_lsb_vs_exact=0.0, rms_lsb_vs_exact=0.0,
                   mean_signed_lsb=0.0)
    else:
        h = hist[:st.hist_len]
        mse_exact = st.sum_exact2 / n
        out.update(
            max_abs_lsb=int(st.hist_len - 1),
            mean_abs_lsb=int(np.dot(h, np.arange(h.size))) / n,
            rms_lsb=math.sqrt(st.sum_err2 / n),
            mean_signed_lsb=st.sum_err / n,
            exact_fraction=int(h[0]) / n,
            within_1lsb_fraction=int(h[:2].sum()) / n,
            error_histogram=[int(c) for c in h],
            max_abs_lsb_vs_exact=float(st.max_exact),
            rms_lsb_vs_exact=math.sqrt(mse_exact),
            psnr_db=None if mse_exact == 0 else 10.0 * math.log10(scale * scale / mse_exact),
        )
    return out, over[:st.n_over]


def shading_error(model_rgb, model_id, ref_rgb, ref_id, out_bits: int, depth_unit: bool = False) -> dict:
    return frame_errors(model_rgb, model_id, ref_rgb, ref_id, out_bits, depth_unit)[0]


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
