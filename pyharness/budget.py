"""Error-budget reports (`spanfx budget`): where the error comes from, stage by stage, against
a budget, with analytic bounds beside the measurements and the cheapest measured fix.

Stages and what "exact" means for each (its widths raised to the model's limits, its method
exact); positions are never changed, so coverage is the same in every variant:
  input      boundary quantisation of colours, normals and light vectors (16 fraction bits)
  interp     setup and span DDA: exact reciprocal at 28 bits, gradients and accumulators at the
             widest the 62-bit datapath allows, 8 integer bits, prestep
  normalise  exact normaliser, 24-bit N.N, 16-bit unit vectors
  power      exact specular power at 16 bits
  shader     20-bit colour sum, round to nearest even
  output     the reference's rounding (half to even) at the design's output bits
Phong-only stages are left out of Gouraud and flat scenes. Attribution renders the design,
each stage made exact alone, each stage left approximate alone (all others exact), and all
stages exact. docs/reports.md lists the keys of report.json.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import re
from pathlib import Path

import numpy as np

from . import design as design_mod
from . import images, metrics
from .render import Frame, render, shading_error_of
from .stream import atomic_write

STAGES = ("input", "interp", "normalise", "power", "shader", "output")
PHONG_STAGES = ("normalise", "power", "shader")


def exact_fields(stage: str, d: dict) -> dict:
    """The fields that make `stage` exact, within the model's limits, for design d."""
    if stage == "input":
        return {"color_frac_bits": 16, "normal_frac_bits": 16, "color_round": "half_even"}
    if stage == "interp":
        room = 58 - design_mod.coord_int_bits(d) - d["subpixel_bits"] - 8
        return {"recip_method": "exact", "recip_frac_bits": 28, "grad_round": "half_even", "prestep": True,
                "dda_int_bits": 8, "dda_frac_bits": min(32, room), "normal_dda_int_bits": 8,
                "normal_dda_frac_bits": min(28, room)}
    if stage == "normalise":
        return {"norm_method": "exact", "norm_sq_frac_bits": 24, "unit_frac_bits": 16}
    if stage == "power":
        return {"power_method": "exact", "power_frac_bits": 16}
    if stage == "shader":
        return {"shade_frac_bits": 20, "shade_round": "half_even"}
    if stage == "output":
        return {"out_round": "half_even"}
    raise ValueError(stage)


def variant(d: dict, exact: tuple[str, ...]) -> dict:
    """d with the given stages exact. Where an exact stage's width would break a combination rule
    against an approximate one (accumulator fraction bits >= boundary fraction bits), the exact
    stage is held at the approximate one's width."""
    v = dict(d)
    for s in exact:
        v.update(exact_fields(s, d))
    v["color_frac_bits"] = min(v["color_frac_bits"], v["dda_frac_bits"])
    v["normal_frac_bits"] = min(v["normal_frac_bits"], v["normal_dda_frac_bits"])
    v["norm_sq_frac_bits"] = min(v["norm_sq_frac_bits"], 2 * v["normal_dda_frac_bits"])
    return design_mod.resolve(v)


def errors(f: Frame) -> dict:
    m = shading_error_of(f)
    _, code = metrics.reference_codes(f.ref_rgb, f.design["out_bits"])
    both = (f.model_id >= 0) & (f.ref_id >= 0)
    a = np.abs(f.model_rgb[both].astype(np.float64) - code[both])
    m["p999_abs_lsb"] = float(np.percentile(a, 99.9)) if a.size else 0.0
    m["saturation_events"] = {k: v for k, v in f.counters["sat"].items() if v}
    m["norm_degenerate_pixels"] = f.counters["norm_degenerate"]
    m["cycles_total"] = f.counters["cycles_total"]
    return m


FIGS = ("max_abs_lsb", "rms_lsb", "p999_abs_lsb", "mean_abs_lsb", "exact_fraction", "within_1lsb_fraction",
        "psnr_db")


def summary(e: dict) -> dict:
    return {k: e[k] for k in FIGS} | {"saturation_events": e["saturation_events"],
                                      "norm_degenerate_pixels": e["norm_degenerate_pixels"],
                                      "cycles_total": e["cycles_total"]}


# ---------------------------------------------------------------------------------------------
# analytic bounds, in output LSB, of each stage left approximate alone

def _plane_gradients(pos: np.ndarray, val: np.ndarray):
    """Exact per-triangle gradients of a linear attribute: pos (P, 3, 2) pixels, val (P, 3, C)."""
    d1, d2 = pos[:, 1] - pos[:, 0], pos[:, 2] - pos[:, 0]
    area = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    safe = np.where(area == 0, 1.0, area)
    dv1, dv2 = val[:, 1] - val[:, 0], val[:, 2] - val[:, 0]
    gx = (dv1 * d2[:, 1:2] - dv2 * d1[:, 1:2]) / safe[:, None]
    gy = (dv2 * d1[:, 0:1] - dv1 * d2[:, 0:1]) / safe[:, None]
    return np.abs(gx), np.abs(gy), area != 0


def _recip_rel(d: dict) -> float:
    if d["recip_method"] == "exact":
        return 2.0 ** -d["recip_frac_bits"]
    rf, k = d["recip_frac_bits"], d["recip_seed_bits"]
    e = 2.0 ** -(k + 1) + 2.0 ** -rf
    for _ in range(d["recip_iterations"]):
        e = e * e + 3 * 2.0 ** -rf
    return 2 * (e + 2.0 ** -rf)


def _norm_rel(d: dict, min_len: float) -> float:
    """Relative error of the normaliser's 1/sqrt (normalise.h), for |N| >= min_len."""
    m, fr, k = d["norm_method"], d["norm_frac_bits"], d["norm_lut_bits"]
    if m == "exact":
        return 0.0
    s_lo = min_len * min_len
    if m in ("none", "taylor1", "taylor2"):
        if s_lo < 0.5:
            return math.inf
        return {"none": 0.4143, "taylor1": 0.1643, "taylor2": 0.0705}[m] + 4 * 2.0 ** -fr
    if m == "lut":
        lsb = 2.0 ** (fr - k + 1) + 0.5
    elif m == "lut_lerp":
        lsb = 3 * 2.0 ** (fr - 2 * k) + 1.5
    else:
        e = 2.0 ** -k + 0.5 * 2.0 ** -fr
        for _ in range(d["norm_nr_iterations"]):
            e = 1.5 * e * e + 2.0 ** -fr
        lsb = 2 * e * 2.0 ** fr + 1
    # the squared length itself is truncated to f_s bits: relative 2^-f_s / s
    return lsb * 2.0 ** -fr + 0.5 * 2.0 ** -d["norm_sq_frac_bits"] / max(s_lo, 1e-30)


def power_abs(d: dict, n: float) -> float:
    """Absolute error in value of x^n from the power unit, x exact to f bits (power.h)."""
    f, k, m = d["power_frac_bits"], d["power_lut_bits"], d["power_method"]
    if m == "exact":
        v = 2.0 ** -(f + 1)
    elif m == "lut":
        v = min(1.0, n * 2.0 ** -(k + 1)) + 2.0 ** -(f + 1)
    elif m == "lut_lerp":
        v = min(1.0, n * (n - 1) / 8 * 2.0 ** (-2 * k)) + 1.5 * 2.0 ** -f
    elif m == "squaring":
        v = min(n, 2 ** (f // 2)) * 2.0 ** -f
    else:
        v = 0.21
    return v


def bounds(f: Frame) -> dict:
    """Worst-case error in output LSB of each stage left approximate with all others exact,
    from the design's formats and the scene's stream. +1 LSB covers the output rounding of the
    model against the rounded reference."""
    d, s = f.design, f.stream
    scale = float(2 ** d["out_bits"] - 1)
    P = s.n_prims
    pos = np.stack([s.x, s.y], axis=1).reshape(P, 3, 2)
    shading = s.prim_shading
    out = {}
    phong = shading == 2
    gouraud = shading == 1
    # colours of the shading model (Phong): diffuse sum and specular sum with its exponent
    K = s.light_dir.shape[0]
    dif = s.mat_diffuse.reshape(-1, K, 3).sum(axis=1).max() if K and s.mat_diffuse.size else 0.0
    spe = s.mat_specular.reshape(-1, K, 3).sum(axis=1).max() if K and s.mat_specular.size else 0.0
    n_max = float(s.mat_shininess.max()) if s.mat_shininess.size else 1.0
    sens = dif + n_max * spe  # |d colour / d x| for x = N.L, N.H
    # smallest interpolated normal length: the widest vertex-normal angle of any Phong triangle
    min_len = 1.0
    if phong.any():
        nrm = s.normal.reshape(P, 3, 3)[phong]
        cosines = np.minimum.reduce([np.einsum("ij,ij->i", nrm[:, a], nrm[:, b]) for a, b in ((0, 1), (1, 2), (0, 2))])
        min_len = math.sqrt(max(0.0, (1 + float(cosines.min())) / 2))
    ext = (pos.max(axis=1) - pos.min(axis=1))  # (P, 2) width, height in pixels
    # input
    cf, nf = d["color_frac_bits"], d["normal_frac_bits"]
    q = 2.0 ** -(cf + (0 if d["color_round"] == "trunc" else 1))
    qn = 2.0 ** -(nf + (0 if d["color_round"] == "trunc" else 1))
    e_in = q * scale if (gouraud.any() or (shading == 0).any()) else 0.0
    if phong.any():
        unit_q = math.sqrt(3) * 2.0 ** -(d["unit_frac_bits"] + 1)  # frame-constant L and H
        e_in = max(e_in, (sens * (math.sqrt(3) * qn / max(min_len, 1e-9) + unit_q) + q * (1 + 2 * K)) * scale)
    out["input"] = e_in
    # interp: start, edge steps and span steps each carry the gradient's error (setup.h, edgewalk.h)
    e_int = 0.0
    rel = _recip_rel(d)
    for mask, attr, frac in ((gouraud, s.color, d["dda_frac_bits"]), (phong, s.normal, d["normal_dda_frac_bits"])):
        if not mask.any():
            continue
        val = attr.reshape(P, 3, 3)[mask]
        gx, gy, ok = _plane_gradients(pos[mask], val)
        # a pixel r rows below its left edge's start and dx columns from it carries the start's
        # rounding, r times gy's error and dx times gx's: r <= h + 1, |dx| <= w + 1
        w, h = ext[mask, 0:1], ext[mask, 1:2]
        q_g = 2.0 ** -(frac + (0 if d["grad_round"] == "trunc" else 1))
        e = (gx * (w + 1) + gy * (h + 1)) * rel + (3 + w + h) * q_g
        e = e[ok].max() if ok.any() else 0.0
        if attr is s.normal:
            e = sens * math.sqrt(3) * e / max(min_len, 1e-9)
        if not d["prestep"]:
            gmax = (gx + gy)[ok].max() if ok.any() else 0.0
            e += gmax * 2.0 ** -d["subpixel_bits"] * (sens if attr is s.normal else 1.0)
        e_int = max(e_int, e * scale)
    out["interp"] = e_int
    if phong.any():
        fu = d["unit_frac_bits"]
        unit_q = math.sqrt(3) * 2.0 ** -(fu + 1)
        out["normalise"] = min(scale, (sens * (_norm_rel(d, min_len) + 2 * unit_q)) * scale)
        out["power"] = min(scale, (spe * (power_abs(d, n_max) + min(1.0, n_max * 2.0 ** -(d["power_frac_bits"] + 1))))
                           * scale)
        pf = d["power_frac_bits"]
        out["shader"] = ((dif + spe) * 2.0 ** -(pf + 1) * 2 + 2.0 ** -(d["shade_frac_bits"] + 1)) * scale
    out["output"] = 1.0 if d["out_round"] == "trunc" else 0.5
    return {k: round(min(v, scale) + 1.0, 3) for k, v in out.items()}


# ---------------------------------------------------------------------------------------------
# budgets

_COND = re.compile(r"^\s*([a-z0-9_]+)\s*(<=|>=|<|>)\s*([-+0-9.eE]+)\s*$")


def area_ge(d: dict, f: Frame) -> float:
    return metrics.area_figures(design_mod.to_struct(d), f.stream)["area_ge"]


def area_cost(d: dict, change: dict, f: Frame) -> float:
    """Gate equivalents a change adds to the chip this scene needs (area.h); a change that saves
    area costs nothing. Cycles are reported beside it when measured."""
    try:
        return round(max(0.0, area_ge(design_mod.resolve(d, change), f) - area_ge(d, f)), 1)
    except design_mod.DesignError:
        return math.inf


def parse_budget(text: str) -> list[tuple[str, str, float]]:
    """'max_abs_lsb<=1, exact_fraction>=0.99' -> [(key, op, value)]; keys are metrics figures."""
    out = []
    for part in text.split(","):
        if not part.strip():
            continue
        m = _COND.match(part)
        if not m:
            raise ValueError(f"budget: cannot read {part.strip()!r}; expected KEY<=VALUE or KEY>=VALUE, "
                             f"e.g. max_abs_lsb<=1, exact_fraction>=0.99")
        key, op, val = m.group(1), m.group(2), float(m.group(3))
        if key not in FIGS:
            raise ValueError(f"budget: unknown figure {key!r}; known: {', '.join(FIGS)}")
        out.append((key, op, val))
    return out


def meets(e: dict, budget) -> list[str]:
    """The conditions of the budget that e breaks."""
    broken = []
    for key, op, val in budget:
        x = e[key]
        if x is None:  # psnr of a bit-exact image
            x = math.inf
        ok = {"<=": x <= val, ">=": x >= val, "<": x < val, ">": x > val}[op]
        if not ok:
            broken.append(f"{key} = {x:.6g}, needs {op} {val:g}")
    return broken


def candidates(stage: str, d: dict) -> list[tuple[str, dict, float]]:
    """Changes that make a stage more accurate, with a rough weight used only to break ties of the
    area model (area.h), which ranks them (see area_cost)."""
    c = []
    if stage == "input":
        for b in (2, 4):
            if d["color_frac_bits"] + b <= 16:
                c.append((f"color_frac_bits {d['color_frac_bits']} -> {d['color_frac_bits'] + b}",
                          {"color_frac_bits": d["color_frac_bits"] + b,
                           "dda_frac_bits": max(d["dda_frac_bits"], d["color_frac_bits"] + b)}, 9 * b))
            if d["normal_frac_bits"] + b <= 16:
                c.append((f"normal_frac_bits {d['normal_frac_bits']} -> {d['normal_frac_bits'] + b}",
                          {"normal_frac_bits": d["normal_frac_bits"] + b,
                           "normal_dda_frac_bits": max(d["normal_dda_frac_bits"], d["normal_frac_bits"] + b)}, 9 * b))
    elif stage == "interp":
        for b in (2, 4, 8):
            if d["dda_frac_bits"] + b <= 32:
                c.append((f"dda_frac_bits {d['dda_frac_bits']} -> {d['dda_frac_bits'] + b}",
                          {"dda_frac_bits": d["dda_frac_bits"] + b}, 9 * b))
            if d["normal_dda_frac_bits"] + b <= 28:
                c.append((f"normal_dda_frac_bits {d['normal_dda_frac_bits']} -> {d['normal_dda_frac_bits'] + b}",
                          {"normal_dda_frac_bits": d["normal_dda_frac_bits"] + b}, 9 * b))
        if d["dda_int_bits"] < 8:
            c.append((f"dda_int_bits {d['dda_int_bits']} -> 8", {"dda_int_bits": 8}, 9 * (8 - d["dda_int_bits"])))
        if d["recip_method"] == "nr":
            c.append((f"recip_iterations {d['recip_iterations']} -> {d['recip_iterations'] + 1}",
                      {"recip_iterations": min(4, d["recip_iterations"] + 1)}, 2))
        if d["recip_frac_bits"] < 28:
            c.append((f"recip_frac_bits {d['recip_frac_bits']} -> 28", {"recip_frac_bits": 28},
                      (28 - d["recip_frac_bits"]) * 2))
        if not d["prestep"]:
            c.append(("prestep on", {"prestep": True}, 6))
    elif stage == "normalise":
        order = ["none", "taylor1", "taylor2", "lut", "lut_lerp", "lut_nr", "exact"]
        here = order.index(d["norm_method"])
        for m in order[here + 1:]:
            c.append((f"norm_method {d['norm_method']} -> {m}", {"norm_method": m}, 20 + 10 * order.index(m)))
        if d["norm_method"] in ("lut", "lut_lerp", "lut_nr"):
            for b in (1, 2):
                if d["norm_lut_bits"] + b <= 12:
                    c.append((f"norm_lut_bits {d['norm_lut_bits']} -> {d['norm_lut_bits'] + b}",
                              {"norm_lut_bits": d["norm_lut_bits"] + b},
                              3 * 2 ** (d["norm_lut_bits"] + b - 2) * (d["norm_frac_bits"] + 1) / 64))
        if d["norm_method"] == "lut_nr" and d["norm_nr_iterations"] < 3:
            c.append((f"norm_nr_iterations {d['norm_nr_iterations']} -> {d['norm_nr_iterations'] + 1}",
                      {"norm_nr_iterations": d["norm_nr_iterations"] + 1}, 24))
        if d["unit_frac_bits"] < 16:
            c.append((f"unit_frac_bits {d['unit_frac_bits']} -> 16", {"unit_frac_bits": 16},
                      9 * (16 - d["unit_frac_bits"])))
    elif stage == "power":
        order = ["schlick", "squaring", "lut", "lut_lerp", "exact"]
        here = order.index(d["power_method"])
        for m in order[here + 1:]:
            c.append((f"power_method {d['power_method']} -> {m}", {"power_method": m}, 20 + 10 * order.index(m)))
        if d["power_method"] in ("lut", "lut_lerp"):
            for b in (1, 2, 3):
                if d["power_lut_bits"] + b < d["power_frac_bits"]:
                    c.append((f"power_lut_bits {d['power_lut_bits']} -> {d['power_lut_bits'] + b}",
                              {"power_lut_bits": d["power_lut_bits"] + b},
                              (2 ** (d["power_lut_bits"] + b) + 1) * (d["power_frac_bits"] + 1) / 64))
        for b in (2, 4):
            if d["power_frac_bits"] + b <= 16:
                c.append((f"power_frac_bits {d['power_frac_bits']} -> {d['power_frac_bits'] + b}",
                          {"power_frac_bits": d["power_frac_bits"] + b}, 4 * b))
    elif stage == "shader":
        if d["shade_frac_bits"] < 20:
            c.append((f"shade_frac_bits {d['shade_frac_bits']} -> 20", {"shade_frac_bits": 20},
                      3 * (20 - d["shade_frac_bits"])))
    elif stage == "output" and d["out_round"] != "half_even":
        c.append((f"out_round {d['out_round']} -> half_even", {"out_round": "half_even"}, 1))
    return sorted(c, key=lambda t: t[2])


# ---------------------------------------------------------------------------------------------
# pictures

def _fig_png(fig) -> bytes:
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return buf.getvalue()


def _image_png(rgb8: np.ndarray) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h, w = rgb8.shape[:2]
    fig = plt.figure(figsize=(w / 100, h / 100), dpi=100)
    ax = fig.add_axes([0, 0, 1, 1])
    ax.imshow(rgb8, interpolation="nearest")
    ax.axis("off")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def span_positions(ids: np.ndarray):
    """Per pixel: the length of its span (run of one primitive along the row) and its position
    from the span's left end."""
    H, W = ids.shape
    start = np.zeros_like(ids)
    length = np.zeros_like(ids)
    for j in range(H):
        row = ids[j]
        change = np.flatnonzero(np.diff(row)) + 1
        bounds_ = np.concatenate([[0], change, [W]])
        for a, b in zip(bounds_[:-1], bounds_[1:]):
            if row[a] >= 0:
                start[j, a:b] = np.arange(b - a)
                length[j, a:b] = b - a
    return length, start


def pictures(f: Frame) -> dict[str, bytes]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bits = f.design["out_bits"]
    scale = 2 ** bits - 1
    out = {}
    out["model.png"] = _image_png((f.model_rgb.astype(np.float64) / scale * 255 + 0.5).astype(np.uint8))
    out["reference.png"] = _image_png((np.clip(f.ref_rgb, 0, 1) * 255 + 0.5).astype(np.uint8))
    emap = metrics.error_lsb_map(f.model_rgb, f.model_id, f.ref_rgb, f.ref_id, bits)
    out["error_map.png"] = _image_png(images.error_map_rgb(emap))
    covered = emap >= 0
    err = emap[covered]
    fig, ax = plt.subplots(figsize=(6, 3.4))
    hist = np.bincount(err.astype(np.int64)) if err.size else np.zeros(1)
    ax.bar(np.arange(hist.size), np.maximum(hist, 0.8), color="tab:blue")
    ax.set_yscale("log")
    ax.set_xlabel("|error| (output LSB, max over channels)")
    ax.set_ylabel("pixels")
    ax.set_title("error histogram")
    out["histogram.png"] = _fig_png(fig)
    length, pos = span_positions(f.model_id)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    for ax, x, label in ((axes[0], length[covered], "span length (pixels)"),
                         (axes[1], pos[covered], "position along the span (pixels from its left end)")):
        if x.size:
            edges = np.unique(np.geomspace(1, max(2, x.max() + 1), 24).astype(int))
            idx = np.clip(np.searchsorted(edges, x + 1) - 1, 0, len(edges) - 2)
            mean = np.bincount(idx, weights=err, minlength=len(edges) - 1) / np.maximum(
                np.bincount(idx, minlength=len(edges) - 1), 1)
            mx = np.zeros(len(edges) - 1)
            np.maximum.at(mx, idx, err)
            ax.step(edges[:-1], mean, where="post", label="mean")
            ax.step(edges[:-1], mx, where="post", label="max")
            ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("|error| (LSB)")
        ax.legend()
    fig.suptitle("error against span length and position along the span (DDA drift)")
    out["span.png"] = _fig_png(fig)
    s = f.stream
    if np.any(s.prim_shading == 2):
        P = s.n_prims
        nrm = s.normal.reshape(P, 3, 3)
        cos = np.minimum.reduce([np.einsum("ij,ij->i", nrm[:, a], nrm[:, b]) for a, b in ((0, 1), (1, 2), (0, 2))])
        ang = np.degrees(np.arccos(np.clip(cos, -1, 1)))
        pix_ang = ang[np.maximum(f.model_id, 0)][covered & (s.prim_shading[np.maximum(f.model_id, 0)] == 2)]
        pix_err = emap[covered & (s.prim_shading[np.maximum(f.model_id, 0)] == 2)]
        fig, ax = plt.subplots(figsize=(6, 3.4))
        if pix_ang.size:
            bins = np.linspace(0, max(1.0, pix_ang.max()), 25)
            idx = np.clip(np.digitize(pix_ang, bins) - 1, 0, len(bins) - 2)
            mx = np.zeros(len(bins) - 1)
            np.maximum.at(mx, idx, pix_err)
            mean = np.bincount(idx, weights=pix_err, minlength=len(bins) - 1) / np.maximum(
                np.bincount(idx, minlength=len(bins) - 1), 1)
            ax.step(bins[:-1], mean, where="post", label="mean")
            ax.step(bins[:-1], mx, where="post", label="max")
            ax.legend()
        ax.set_xlabel("widest angle between the triangle's vertex normals (degrees)")
        ax.set_ylabel("|error| (LSB)")
        ax.set_title("Phong: error against the vertex normals' angle")
        out["normal_angle.png"] = _fig_png(fig)
    return out


# ---------------------------------------------------------------------------------------------
# the report

def build(scene: str, overrides: dict | None = None, budget_text: str | None = None, width=None, height=None,
          progress=None) -> tuple[dict, dict[str, bytes]]:
    say = progress or (lambda m: None)
    say("design")
    f = render(scene, overrides, width, height)
    d = f.design
    W, H = d["width"], d["height"]
    has_phong = bool(np.any(f.stream.prim_shading == 2))
    stages = [s for s in STAGES if has_phong or s not in PHONG_STAGES]
    base = errors(f)
    runs = {"design": summary(base)}
    exact_all = variant(d, tuple(stages))
    say("all stages exact")
    runs["all_exact"] = summary(errors(render(scene, exact_all, W, H)))
    attribution = []
    bnd = bounds(f)
    for s in stages:
        say(f"stage {s}")
        only_exact = errors(render(scene, variant(d, (s,)), W, H))
        alone = errors(render(scene, variant(d, tuple(x for x in stages if x != s)), W, H))
        row = {"stage": s, "exact_fields": exact_fields(s, d), "this_stage_exact": summary(only_exact),
               "only_this_stage_approximate": summary(alone), "bound_lsb": bnd[s],
               "contribution_rms_lsb": round(max(0.0, base["rms_lsb"] - only_exact["rms_lsb"]), 6)}
        sat = {k: v for k, v in alone["saturation_events"].items() if k not in ("output",)}
        row["bound_applies"] = not sat and not alone["norm_degenerate_pixels"]
        row["above_bound"] = bool(row["bound_applies"] and alone["max_abs_lsb"] > bnd[s])
        attribution.append(row)
    attribution.sort(key=lambda r: (-r["only_this_stage_approximate"]["rms_lsb"], -r["contribution_rms_lsb"]))
    for rank, r in enumerate(attribution, 1):
        r["rank"] = rank
    report = {
        "scene": {"name": f.scene.name, "width": W, "height": H, "primitives": f.stream.n_prims},
        "design": d,
        "stages": stages,
        "runs": runs,
        "attribution": attribution,
        "bound_errors": [r["stage"] for r in attribution if r["above_bound"]],
        "cost": {"cycles_total": f.counters["cycles_total"], "cycles_by_unit": metrics.cost_figures(f.counters, d)[
            "cycles_by_unit"], "frame_time_ms": f.counters["cycles_total"] / (d["clock_mhz"] * 1e3),
                 "clock_mhz": d["clock_mhz"], **metrics.area_figures(design_mod.to_struct(d), f.stream)},
    }
    if budget_text:
        budget = parse_budget(budget_text)
        check = {"budget": budget_text, "design_breaks": meets(base, budget), "stages": []}
        fixes = {}
        for r in attribution:
            s = r["stage"]
            broken = meets(r["only_this_stage_approximate"], budget)
            entry = {"stage": s, "breaks": broken, "fix": None, "tried": []}
            others = tuple(x for x in stages if x != s)
            # a stage's fix is judged with every other stage exact: does this stage then fit? The
            # changes are tried cheapest first, each on top of those that helped so far (greedy).
            kept, kept_labels, kept_cost = {}, [], 0.0
            best_rms = r["only_this_stage_approximate"]["rms_lsb"]
            ranked = sorted(((label, change, area_cost(d, change, f)) for label, change, _ in candidates(s, d)),
                            key=lambda t: t[2])
            for label, change, cost in ranked if broken else []:
                trial_change = {**kept, **change}
                labels = [l for l, fields in kept_labels if not set(fields) <= set(change)] + [label]
                say(f"try {' + '.join(labels)}")
                try:
                    trial = variant(design_mod.resolve(d, trial_change), others)
                except design_mod.DesignError:
                    continue
                e = errors(render(scene, trial, W, H))
                ok = not meets(e, budget)
                trial_cost = area_cost(d, trial_change, f)
                entry["tried"].append({"change": " + ".join(labels), "cost": trial_cost, "meets_budget": ok,
                                       **{k: e[k] for k in ("max_abs_lsb", "rms_lsb", "exact_fraction", "cycles_total")}})
                if ok:
                    entry["fix"] = {"change": " + ".join(labels), "fields": trial_change, "cost": trial_cost,
                                    "measured": summary(e)}
                    fixes.update(trial_change)
                    break
                if e["rms_lsb"] < best_rms:
                    best_rms = e["rms_lsb"]
                    kept = trial_change
                    kept_labels = [(l, fld) for l, fld in kept_labels if not set(fld) <= set(change)] + [(label, change)]
            check["stages"].append(entry)
        if fixes:
            say("design with every fix")
            fixed = design_mod.resolve(d, fixes)
            e = errors(render(scene, fixed, W, H))
            check["with_all_fixes"] = {"fields": fixes, "measured": summary(e), "breaks": meets(e, budget)}
        report["budget"] = check
    say("pictures")
    return report, pictures(f)


def markdown(report: dict, pics: dict) -> str:
    r = report
    out = [f"# Error budget: {r['scene']['name']} ({r['scene']['width']}x{r['scene']['height']})", ""]
    dz = r["runs"]["design"]
    out += [f"Design: max {dz['max_abs_lsb']} LSB, RMS {dz['rms_lsb']:.4f}, p99.9 {dz['p999_abs_lsb']:.2f}, "
            f"exact {100 * dz['exact_fraction']:.3f} %. All stages exact: max {r['runs']['all_exact']['max_abs_lsb']} LSB. "
            f"Cost: {r['cost']['cycles_total']:,} cycles, {r['cost']['frame_time_ms']:.3f} ms at {r['cost']['clock_mhz']:g} MHz, "
            f"{r['cost']['area_ge']:,.0f} GE (" + ", ".join(f"{k} {v:,.0f}" for k, v in r['cost']['area_by_unit'].items() if v)
            + "); left out: " + (", ".join(f"{k} ({v})" for k, v in r['cost']['units_omitted'].items()) or "nothing") + ".",
            "", "## Attribution by stage", "",
            "| rank | stage | only this stage approximate: max / RMS / p99.9 | this stage exact: max / RMS | bound | |",
            "|---|---|---|---|---|---|"]
    for a in r["attribution"]:
        al, ex = a["only_this_stage_approximate"], a["this_stage_exact"]
        flag = "ABOVE BOUND: model or bound error" if a["above_bound"] else ("bound void: saturation counted"
                                                                             if not a["bound_applies"] else "")
        out.append(f"| {a['rank']} | {a['stage']} | {al['max_abs_lsb']} / {al['rms_lsb']:.4f} / {al['p999_abs_lsb']:.2f} | "
                   f"{ex['max_abs_lsb']} / {ex['rms_lsb']:.4f} | {a['bound_lsb']:g} | {flag} |")
    if "budget" in r:
        b = r["budget"]
        out += ["", f"## Budget: `{b['budget']}`", "",
                "The design " + ("meets it." if not b["design_breaks"] else "breaks: " + "; ".join(b["design_breaks"])),
                "", "| stage | breaks | cheapest fix (measured) |", "|---|---|---|"]
        for s in b["stages"]:
            fix = s["fix"]
            fx = (f"{fix['change']} (+{fix['cost']:g} GE, {fix['measured']['cycles_total']:,} cycles): max "
                  f"{fix['measured']['max_abs_lsb']} LSB, "
                  f"exact {100 * fix['measured']['exact_fraction']:.2f} %") if fix else ("-" if not s["breaks"] else
                                                                                        "none of the candidates meets it")
            out.append(f"| {s['stage']} | {'; '.join(s['breaks']) or '-'} | {fx} |")
        if "with_all_fixes" in b:
            w = b["with_all_fixes"]
            out += ["", f"The design with every fix ({', '.join(f'{k} = {v}' for k, v in w['fields'].items())}): "
                        f"max {w['measured']['max_abs_lsb']} LSB, RMS {w['measured']['rms_lsb']:.4f}, exact "
                        f"{100 * w['measured']['exact_fraction']:.3f} %: "
                        + ("meets the budget." if not w["breaks"] else "still breaks " + "; ".join(w["breaks"]) + ".")]
    out += ["", "## Pictures", ""] + [f"![{k}]({k})" for k in pics]
    return "\n".join(out) + "\n"


def html_page(report: dict, pics: dict) -> str:
    md = markdown(report, pics)
    body = []
    for line in md.splitlines():
        if line.startswith("# "):
            body.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.startswith("## "):
            body.append(f"<h2>{html.escape(line[3:])}</h2>")
        elif line.startswith("|"):
            if set(line.replace("|", "").strip()) <= {"-"}:
                continue
            cells = [html.escape(c.strip()) for c in line.strip("|").split("|")]
            body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
        elif line.startswith("!["):
            name = line[2:line.index("]")]
            data = base64.b64encode(pics[name]).decode()
            body.append(f'<figure><img alt="{html.escape(name)}" src="data:image/png;base64,{data}">'
                        f"<figcaption>{html.escape(name)}</figcaption></figure>")
        elif line.strip():
            body.append(f"<p>{html.escape(line)}</p>")
    # wrap consecutive rows in tables
    out, in_table = [], False
    for b in body:
        if b.startswith("<tr>") and not in_table:
            out.append("<table>")
            in_table = True
        if not b.startswith("<tr>") and in_table:
            out.append("</table>")
            in_table = False
        out.append(b)
    if in_table:
        out.append("</table>")
    style = ("body{font-family:sans-serif;max-width:1200px;margin:2em auto}table{border-collapse:collapse}"
             "td{border:1px solid #ccc;padding:3px 8px;font-size:90%}img{max-width:100%}")
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{html.escape(report['scene']['name'])} "
            f"error budget</title><style>{style}</style></head><body>\n" + "\n".join(out) + "\n</body></html>\n")


def write(report: dict, pics: dict, out: Path) -> None:
    out = Path(out)
    text = json.dumps(report, indent=1, default=float) + "\n"
    atomic_write(out / "report.json", lambda f: f.write(text.encode()))
    md = markdown(report, pics)
    atomic_write(out / "report.md", lambda f: f.write(md.encode()))
    for name, data in pics.items():
        atomic_write(out / name, lambda f, d=data: f.write(d))
    page = html_page(report, pics)
    atomic_write(out / "report.html", lambda f: f.write(page.encode()))
