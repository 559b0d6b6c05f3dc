"""Error-budget reports (`spanfx budget`): where the error comes from, stage by stage, against
a budget, with analytic bounds beside the measurements and the cheapest measured fix.

Stages and what "exact" means for each (its widths raised to the model's limits, its method
exact); positions are never changed, so coverage is the same in every variant:
  input      boundary quantisation of colours, normals and light vectors (16 fraction bits)
  interp     setup and span DDA: exact reciprocal at 28 bits, gradients and accumulators at the
             widest the 62-bit datapath allows, 8 integer bits, prestep
  persp      interp = perspective: the exact divider, 1/w at the boundary at 24 bits (held to
             the accumulators' fraction bits); only for designs and scenes that have the divider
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

from . import bounds as bounds_mod
from . import design as design_mod
from . import images, metrics
from .render import Frame, frame_bounds, render, shading_error_of
from .stream import atomic_write

STAGES = ("input", "interp", "persp", "normalise", "power", "shader", "output")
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
    if stage == "persp":
        return {"persp_method": "exact", "persp_frac_bits": 24}
    if stage == "normalise":
        return {"norm_method": "exact", "norm_sq_frac_bits": 24, "unit_frac_bits": 16}
    if stage == "power":
        return {"power_method": "exact", "power_frac_bits": 16}
    if stage == "shader":
        return {"shade_frac_bits": 20, "shade_round": "half_even"}
    if stage == "output":
        return {"out_round": "half_up"}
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
    v["persp_frac_bits"] = min(v["persp_frac_bits"], v["dda_frac_bits"], v["normal_dda_frac_bits"])
    return design_mod.resolve(v)


def errors(f: Frame) -> dict:
    """The frame's figures, with the design's per-pixel bound checked (pyharness/bounds.py): the
    largest bound of a checked pixel (outside the N.L = 0 gate; None when it reaches full scale:
    no bound), the gate's pixels and their largest bound, the pixels left out because their
    primitive had an event, and the silent pixels (above their bound, no event)."""
    m = shading_error_of(f)
    _, code = metrics.reference_codes(f.ref_rgb, f.design["out_bits"])
    both = (f.model_id >= 0) & (f.ref_id >= 0)
    a = np.abs(f.model_rgb[both].astype(np.float64) - code[both])
    m["p999_abs_lsb"] = float(np.percentile(a, 99.9)) if a.size else 0.0
    m["saturation_events"] = {k: v for k, v in f.counters["sat"].items() if v}
    m["norm_degenerate_pixels"] = f.counters["norm_degenerate"]
    m["cycles_total"] = f.counters["cycles_total"]
    fb = frame_bounds(f)
    c = bounds_mod.check(f, fb)
    scale = float(2 ** f.design["out_bits"] - 1)
    b = c["bound"]
    smooth = b["max_lsb_outside_gate"]
    m["bound_lsb"] = smooth if smooth is not None and smooth < scale else None
    m["gate_pixels"] = b["gate_pixels"]
    gate = fb.gate & fb.measured & ~fb.excused
    gb = float(np.nanmax(np.where(gate[:, :, None], fb.bound, np.nan))) if gate.any() else None
    m["gate_bound_lsb"] = None if gb is None or not np.isfinite(gb) or gb >= scale else round(gb, 3)
    m["excused_pixels"] = b["excused_pixels"]
    m["excused_by"] = b["excused_by"]
    m["silent_pixels"] = c["silent_error_pixels"]
    m["silent_errors"] = c["silent_errors"]
    err = np.abs(f.model_rgb.astype(np.float64) - code).max(axis=2)
    checked = fb.measured & ~fb.excused
    m["checked_max_abs_lsb"] = int(err[checked].max(initial=0))
    vis = visibility_mask(f)
    m["visibility_pixels"] = int(vis.sum())
    m["visibility_max_abs_lsb"] = int(err[vis].max(initial=0))
    return m


def visibility_mask(f: Frame) -> np.ndarray:
    """Pixels both sides drew where another primitive won, on a chip with a depth unit: two
    surfaces within the z-buffer's precision, a visibility error, not a shading one
    (metrics.shading_error leaves them out the same way)."""
    if not f.counters["busy"]["depth"]:
        return np.zeros(f.model_id.shape, bool)
    return (f.model_id >= 0) & (f.ref_id >= 0) & (f.model_id != f.ref_id)


FIGS = ("max_abs_lsb", "rms_lsb", "p999_abs_lsb", "mean_abs_lsb", "exact_fraction", "within_1lsb_fraction",
        "psnr_db")
BOUND_FIGS = ("bound_lsb", "checked_max_abs_lsb", "gate_pixels", "gate_bound_lsb", "excused_pixels", "excused_by",
              "silent_pixels", "visibility_pixels", "visibility_max_abs_lsb")


def summary(e: dict) -> dict:
    return {k: e[k] for k in FIGS + BOUND_FIGS} | {"saturation_events": e["saturation_events"],
                                                   "norm_degenerate_pixels": e["norm_degenerate_pixels"],
                                                   "cycles_total": e["cycles_total"]}


# ---------------------------------------------------------------------------------------------
# budgets

_COND = re.compile(r"^\s*([a-z0-9_]+)\s*(<=|>=|<|>)\s*([-+0-9.eE]+)\s*$")


def area_ge(d: dict, f: Frame, source: str = "model") -> float:
    """The area of the chip the frame's stream needs at design d: the area model's (area.h), or
    synthesized (source "synth", pyharness/synth.py)."""
    if source == "model":
        return metrics.area_figures(design_mod.to_struct(d), f.stream)["area_ge"]
    from . import synth

    return synth.frame_area(d, f.stream, source)["area_ge"]


def area_cost(d: dict, change: dict, f: Frame, source: str = "model") -> float:
    """Gate equivalents a change adds to the chip this scene needs (area.h, or synthesized with
    source "synth"); a change that saves area costs nothing. Cycles are reported beside it when
    measured."""
    try:
        return round(max(0.0, area_ge(design_mod.resolve(d, change), f, source) - area_ge(d, f, source)), 1)
    except design_mod.DesignError:
        return math.inf


def _synth_area(d: dict, f: Frame, say) -> dict:
    from . import synth

    return synth.frame_area(d, f.stream, "synth", progress=say)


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
        key, op = m.group(1), m.group(2)
        try:
            val = float(m.group(3))
        except ValueError:
            val = math.nan
        if not math.isfinite(val):
            raise ValueError(f"budget: {part.strip()!r}: {m.group(3)!r} is not a finite number; expected e.g. "
                             f"{key}{op}1 or {key}{op}1e-3")
        if key not in FIGS:
            raise ValueError(f"budget: unknown figure {key!r}; known: {', '.join(FIGS)}")
        out.append((key, op, val))
    if not out:
        raise ValueError(f"budget: {text!r} has no condition; expected KEY<=VALUE or KEY>=VALUE, comma-separated, "
                         f"e.g. max_abs_lsb<=1, exact_fraction>=0.99")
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
    elif stage == "persp":
        if d["persp_method"] != "exact":
            c.append((f"persp_method {d['persp_method']} -> exact", {"persp_method": "exact"}, 60))
        if d["persp_method"] == "recip":
            if d["persp_recip_iterations"] < 4:
                c.append((f"persp_recip_iterations {d['persp_recip_iterations']} -> {d['persp_recip_iterations'] + 1}",
                          {"persp_recip_iterations": d["persp_recip_iterations"] + 1}, 24))
            if d["persp_recip_seed_bits"] + 2 <= min(10, d["persp_recip_frac_bits"]):
                c.append((f"persp_recip_seed_bits {d['persp_recip_seed_bits']} -> {d['persp_recip_seed_bits'] + 2}",
                          {"persp_recip_seed_bits": d["persp_recip_seed_bits"] + 2},
                          2 ** (d["persp_recip_seed_bits"] + 2) * (d["persp_recip_frac_bits"] + 1) / 64))
        if d["persp_method"] == "subdivide" and d["persp_span"] > 2:
            c.append((f"persp_span {d['persp_span']} -> {d['persp_span'] // 2}", {"persp_span": d["persp_span"] // 2}, 8))
        lim = min(24, d["dda_frac_bits"], d["normal_dda_frac_bits"])
        for b in (2, 4):
            if d["persp_frac_bits"] + b <= lim:
                c.append((f"persp_frac_bits {d['persp_frac_bits']} -> {d['persp_frac_bits'] + b}",
                          {"persp_frac_bits": d["persp_frac_bits"] + b}, 3 * b))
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
    elif stage == "output" and d["out_round"] != "half_up":
        c.append((f"out_round {d['out_round']} -> half_up", {"out_round": "half_up"}, 1))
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
    vis = visibility_mask(f)
    covered = (emap >= 0) & ~vis  # shading plots: the visibility errors are plotted apart
    err = emap[covered]
    if vis.any():
        fig, ax = plt.subplots(figsize=(6, 3.4))
        vh = np.bincount(emap[vis].astype(np.int64))
        ax.bar(np.arange(vh.size), np.maximum(vh, 0.8), color="tab:red")
        ax.set_yscale("log")
        ax.set_xlabel("|error| (output LSB) where another primitive won")
        ax.set_ylabel("pixels")
        ax.set_title(f"visibility errors: {int(vis.sum()):,} pixels within the z-buffer's precision")
        out["visibility.png"] = _fig_png(fig)
    fig, ax = plt.subplots(figsize=(6, 3.4))
    hist = np.bincount(err.astype(np.int64)) if err.size else np.zeros(1)
    ax.bar(np.arange(hist.size), np.maximum(hist, 0.8), color="tab:blue")
    ax.set_yscale("log")
    ax.set_xlabel("|error| (output LSB, max over channels)")
    ax.set_ylabel("pixels")
    ax.set_title("shading error histogram" + (" (visibility errors apart)" if vis.any() else ""))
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
          progress=None, area_source: str = "model") -> tuple[dict, dict[str, bytes]]:
    say = progress or (lambda m: None)
    say("design")
    f = render(scene, overrides, width, height)
    d = f.design
    W, H = d["width"], d["height"]
    has_phong = bool(np.any(f.stream.prim_shading == 2))
    stages = [s for s in STAGES if (has_phong or s not in PHONG_STAGES) and
              (s != "persp" or (d["interp"] == "perspective" and f.counters["busy"]["persp"] > 0))]
    base = errors(f)
    runs = {"design": summary(base) | metrics.flip_figures(f.model_rgb, f.ref_rgb, d["out_bits"])}
    exact_all = variant(d, tuple(stages))
    say("all stages exact")
    runs["all_exact"] = summary(errors(render(scene, exact_all, W, H, gouraud=False)))
    attribution = []
    for s in stages:
        say(f"stage {s}")
        only_exact = errors(render(scene, variant(d, (s,)), W, H, gouraud=False))
        alone = errors(render(scene, variant(d, tuple(x for x in stages if x != s)), W, H, gouraud=False))
        # the bound of the stage alone approximate: the design's per-pixel bound on that variant,
        # where every other stage is exact, so it is this stage's (pyharness/bounds.py)
        row = {"stage": s, "exact_fields": exact_fields(s, d), "this_stage_exact": summary(only_exact),
               "only_this_stage_approximate": summary(alone), "bound_lsb": alone["bound_lsb"],
               "gate_pixels": alone["gate_pixels"], "gate_bound_lsb": alone["gate_bound_lsb"],
               "excused_pixels": alone["excused_pixels"],
               "contribution_rms_lsb": round(max(0.0, base["rms_lsb"] - only_exact["rms_lsb"]), 6)}
        row["bound_applies"] = alone["bound_lsb"] is not None
        row["above_bound"] = alone["silent_pixels"] > 0
        attribution.append(row)
    attribution.sort(key=lambda r: (-r["only_this_stage_approximate"]["rms_lsb"], -r["contribution_rms_lsb"]))
    for rank, r in enumerate(attribution, 1):
        r["rank"] = rank
    from . import provenance

    report = {
        "provenance": provenance.record([f.scene], d),
        "scene": {"name": f.scene.name, "width": W, "height": H, "primitives": f.stream.n_prims},
        "design": d,
        "stages": stages,
        "runs": runs,
        "attribution": attribution,
        "bound_errors": [r["stage"] for r in attribution if r["above_bound"]] + (
            ["design"] if base["silent_pixels"] else []),
        "cost": {"cycles_total": f.counters["cycles_total"], "cycles_by_unit": metrics.cost_figures(f.counters, d)[
            "cycles_by_unit"], "frame_time_ms": f.counters["cycles_total"] / (d["clock_mhz"] * 1e3),
                 "clock_mhz": d["clock_mhz"], **metrics.area_figures(design_mod.to_struct(d), f.stream),
                 **(_synth_area(d, f, say) if area_source == "synth" else {"area_source": "model"})},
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
            ranked = sorted(((label, change, area_cost(d, change, f, area_source)) for label, change, _ in
                             candidates(s, d)),
                            key=lambda t: t[2])
            for label, change, cost in ranked if broken else []:
                trial_change = {**kept, **change}
                labels = [l for l, fields in kept_labels if not set(fields) <= set(change)] + [label]
                say(f"try {' + '.join(labels)}")
                try:
                    trial = variant(design_mod.resolve(d, trial_change), others)
                except design_mod.DesignError:
                    continue
                e = errors(render(scene, trial, W, H, gouraud=False))
                ok = not meets(e, budget)
                trial_cost = area_cost(d, trial_change, f, area_source)
                entry["tried"].append({"change": " + ".join(labels), "cost": trial_cost, "meets_budget": ok,
                                       **{k: e[k] for k in ("max_abs_lsb", "rms_lsb", "exact_fraction", "cycles_total")}})
                if ok:
                    # measured twice: with the other stages exact (does this stage fit?) and on
                    # the design itself (what the change buys as it would be built)
                    on_design = errors(render(scene, design_mod.resolve(d, trial_change), W, H, gouraud=False))
                    entry["fix"] = {"change": " + ".join(labels), "fields": trial_change, "cost": trial_cost,
                                    "measured": summary(e), "on_design": summary(on_design)}
                    fixes.update(trial_change)
                    break
                if e["rms_lsb"] < best_rms:
                    best_rms = e["rms_lsb"]
                    kept = trial_change
                    kept_labels = [(l, fld) for l, fld in kept_labels if not set(fld) <= set(change)] + [(label, change)]
            check["stages"].append(entry)
        fixes = {k: v for k, v in fixes.items() if d.get(k) != v}
        if fixes:
            say("design with every fix")
            fixed = design_mod.resolve(d, fixes)
            e = errors(render(scene, fixed, W, H, gouraud=False))
            check["with_all_fixes"] = {"fields": fixes, "measured": summary(e), "breaks": meets(e, budget),
                                       "area_ge": area_ge(fixed, f, area_source)}
        report["budget"] = check
    say("pictures")
    return report, pictures(f)


def markdown(report: dict, pics: dict) -> str:
    from . import design as design_mod
    from . import images as images_mod
    from . import provenance

    r = report
    out = [f"# Error budget: {r['scene']['name']} ({r['scene']['width']}x{r['scene']['height']})", ""]
    dz = r["runs"]["design"]
    out += [f"Design: shading error max {dz['max_abs_lsb']} LSB, RMS {dz['rms_lsb']:.4f}, p99.9 {dz['p999_abs_lsb']:.2f}, "
            f"exact {100 * dz['exact_fraction']:.3f} %"
            + (f", FLIP mean {dz['flip_mean']:.5f} (max {dz['flip_max']:.3f})" if "flip_mean" in dz else "")
            + f". All stages exact: max {r['runs']['all_exact']['max_abs_lsb']} LSB. "
            f"Cost: {r['cost']['cycles_total']:,} cycles, {r['cost']['frame_time_ms']:.3f} ms at {r['cost']['clock_mhz']:g} MHz, "
            f"{r['cost']['area_ge']:,.0f} GE ({'synthesized by Yosys where the unit has RTL' if r['cost'].get('area_source') == 'synth' else 'area model'}: " + ", ".join(f"{k} {v:,.0f}" for k, v in r['cost']['area_by_unit'].items() if v)
            + "); left out: " + (", ".join(f"{k} ({v})" for k, v in r['cost']['units_omitted'].items()) or "nothing") + "."]
    if dz.get("visibility_pixels"):
        out += ["", f"Visibility errors (not shading): {dz['visibility_pixels']:,} pixels where another primitive won "
                    f"within the z-buffer's precision, up to {dz['visibility_max_abs_lsb']} LSB. They are left out of "
                    f"the shading figures and plots, and shown apart (visibility.png)."]
    out += ["", "## Attribution by stage", "",
            "| rank | stage | only this stage approximate: max / RMS / p99.9 | this stage exact: max / RMS | bound | |",
            "|---|---|---|---|---|---|"]
    for a in r["attribution"]:
        al, ex = a["only_this_stage_approximate"], a["this_stage_exact"]
        notes = []
        if a["above_bound"]:
            notes.append(f"ABOVE BOUND at {al['silent_pixels']} pixels: model or bound error")
        if a["excused_pixels"]:
            notes.append(f"{a['excused_pixels']} pixels of primitives with events left out ("
                         + ", ".join(al["excused_by"]) + ")")
        if a["gate_pixels"]:
            gb = a["gate_bound_lsb"]
            notes.append(f"{a['gate_pixels']} pixels at the N.L = 0 gate, bound "
                         + (f"{gb:g}" if gb is not None else "none"))
        bound = "no bound" if a["bound_lsb"] is None else f"{a['bound_lsb']:g}"
        out.append(f"| {a['rank']} | {a['stage']} | {al['max_abs_lsb']} / {al['rms_lsb']:.4f} / {al['p999_abs_lsb']:.2f} | "
                   f"{ex['max_abs_lsb']} / {ex['rms_lsb']:.4f} | {bound} | {'; '.join(notes)} |")
    if dz.get("visibility_pixels"):
        out.append(f"| - | visibility (depth precision) | {dz['visibility_pixels']:,} pixels, max "
                   f"{dz['visibility_max_abs_lsb']} LSB | - | - | not a shading stage: depth_bits and depth_func |")
    if "budget" in r:
        b = r["budget"]
        out += ["", f"## Budget: {b['budget']}", "",
                "The design " + ("meets it." if not b["design_breaks"] else "breaks: " + "; ".join(b["design_breaks"])),
                "", "| stage | breaks | cheapest fix | with the other stages exact | on the design |", "|---|---|---|---|---|"]
        for st in b["stages"]:
            fix = st["fix"]
            if fix:
                m1, m2 = fix["measured"], fix.get("on_design", fix["measured"])
                cells = [f"{fix['change']} (+{fix['cost']:g} GE)",
                         f"max {m1['max_abs_lsb']} LSB, exact {100 * m1['exact_fraction']:.2f} %",
                         f"max {m2['max_abs_lsb']} LSB, exact {100 * m2['exact_fraction']:.2f} %, "
                         f"{m2['cycles_total']:,} cycles"]
            else:
                cells = ["-" if not st["breaks"] else "none of the candidates meets it", "-", "-"]
            out.append(f"| {st['stage']} | {'; '.join(st['breaks']) or '-'} | " + " | ".join(cells) + " |")
        if "with_all_fixes" in b:
            w = b["with_all_fixes"]
            changed = ", ".join(f"{k}: {r['design'][k]} -> {v}" for k, v in w["fields"].items())
            out += ["", f"The design with every fix ({changed}): "
                        f"max {w['measured']['max_abs_lsb']} LSB, RMS {w['measured']['rms_lsb']:.4f}, exact "
                        f"{100 * w['measured']['exact_fraction']:.3f} %"
                        + (f", {w['area_ge']:,.0f} GE" if "area_ge" in w else "") + ": "
                        + ("meets the budget." if not w["breaks"] else "still breaks " + "; ".join(w["breaks"]) + ".")]
    out += ["", "## Pictures", ""] + [f"![{k}]({k})" for k in pics]
    out += ["", "Error map colours (|error| in output LSB, the largest over the channels):", "",
            "| colour | means |", "|---|---|"]
    for label, rgb in images_mod.legend().items():
        out.append(f"| rgb({rgb[0]}, {rgb[1]}, {rgb[2]}) | {label} |")
    prov = r.get("provenance")
    if prov:
        out += ["", "## Provenance", ""] + provenance.markdown(prov)
    defaults = design_mod.default()
    resolved = (prov or {}).get("design", r["design"])
    out += ["", "## Design", "", "| field | value | default |", "|---|---|---|"]
    for k, v in r["design"].items():
        shown = f"auto = {resolved.get(k)}" if v == "auto" else v
        mark = "" if defaults.get(k) == v else " (changed)"
        out.append(f"| {k} | {shown}{mark} | {defaults.get(k)} |")
    return "\n".join(out) + "\n"


def html_page(report: dict, pics: dict) -> str:
    """The Markdown report as a page of its own (Python-Markdown, tables), the pictures inlined
    and the colour key drawn as swatches."""
    import markdown as md_lib

    body = md_lib.markdown(markdown(report, pics), extensions=["tables"], output_format="html")
    for name, data in pics.items():
        uri = "data:image/png;base64," + base64.b64encode(data).decode()
        body = body.replace(f'src="{name}"', f'src="{uri}"')
    body = re.sub(r"<td>rgb\((\d+), (\d+), (\d+)\)</td>",
                  lambda m: f'<td><span class="sw" style="background:rgb({m[1]},{m[2]},{m[3]})"></span>'
                            f"rgb({m[1]}, {m[2]}, {m[3]})</td>", body)
    style = ("body{font-family:sans-serif;max-width:1200px;margin:2em auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #ccc;padding:3px 8px;font-size:90%}img{max-width:100%}"
             ".sw{display:inline-block;width:1.2em;height:1em;margin-right:.4em;border:1px solid #888;"
             "vertical-align:middle}")
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{html.escape(report['scene']['name'])} "
            f"error budget</title><style>{style}</style></head><body>\n" + body + "\n</body></html>\n")


FILES = ("report.json", "report.md", "report.html", "*.png")


def write(report: dict, pics: dict, out: Path) -> None:
    """The report as one output set (outset.py)."""
    from .outset import OutputSet

    with OutputSet(out, "budget", FILES) as o:
        _write_report(o.path, report, pics)
        o.commit(report.get("provenance"))


def _write_report(where: Path, report: dict, pics: dict) -> None:
    """report.json, report.md, the pictures and report.html into a directory being written."""
    text = json.dumps(report, indent=1, default=float) + "\n"
    atomic_write(where / "report.json", lambda f: f.write(text.encode()))
    md = markdown(report, pics)
    atomic_write(where / "report.md", lambda f: f.write(md.encode()))
    for name, data in pics.items():
        atomic_write(where / name, lambda f, d=data: f.write(d))
    page = html_page(report, pics)
    atomic_write(where / "report.html", lambda f: f.write(page.encode()))


SUITE_FILES = ("suite.md", "suite.json")


def suite_rows(reports: list[dict]) -> list[dict]:
    """Per scene of a suite: the design's figures, its largest stage bound, the stage that adds
    most error, and whether it meets the budget; the worst case is the suite's."""
    rows = []
    for r in reports:
        d = r["runs"]["design"]
        top = r["attribution"][0] if r["attribution"] else None
        bounds = [a["bound_lsb"] for a in r["attribution"] if a["bound_lsb"] is not None]
        rows.append({"scene": r["scene"]["name"], "max_abs_lsb": d["max_abs_lsb"], "rms_lsb": d["rms_lsb"],
                     "exact_fraction": d["exact_fraction"], "visibility_pixels": d.get("visibility_pixels", 0),
                     "flip_mean": d.get("flip_mean"), "largest_stage_bound_lsb": max(bounds) if bounds else None,
                     "top_stage": top["stage"] if top else None, "silent_pixels": d["silent_pixels"],
                     "breaks": r.get("budget", {}).get("design_breaks", []), "area_ge": r["cost"]["area_ge"],
                     "cycles_total": r["cost"]["cycles_total"]})
    return rows


def suite_markdown(rows: list[dict], budget_text: str | None, prov: dict) -> str:
    from . import provenance

    worst = max(rows, key=lambda r: (r["max_abs_lsb"], r["rms_lsb"]))
    out = [f"# Error budget over a suite: {', '.join(r['scene'] for r in rows)}", "",
           f"Worst scene: {worst['scene']} (max {worst['max_abs_lsb']} LSB, RMS {worst['rms_lsb']:.4f})."
           + (f" Budget {budget_text}: " + ("met on every scene." if not any(r["breaks"] for r in rows) else
                                            "broken on " + ", ".join(r["scene"] for r in rows if r["breaks"]) + ".")
              if budget_text else ""), "",
           "| scene | max LSB | RMS | exact | visibility pixels | FLIP | largest stage bound | stage adding most | "
           "silent | budget | area GE | cycles |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        fl = "-" if r["flip_mean"] is None else f"{r['flip_mean']:.5f}"
        b = "-" if r["largest_stage_bound_lsb"] is None else f"{r['largest_stage_bound_lsb']:g}"
        verdict = "-" if not budget_text else ("meets" if not r["breaks"] else "breaks: " + "; ".join(r["breaks"]))
        out.append(f"| [{r['scene']}]({r['scene']}/report.md) | {r['max_abs_lsb']} | {r['rms_lsb']:.4f} | "
                   f"{100 * r['exact_fraction']:.3f} % | {r['visibility_pixels']:,} | {fl} | {b} | {r['top_stage']} | "
                   f"{r['silent_pixels']} | {verdict} | {r['area_ge']:,.0f} | {r['cycles_total']:,} |")
    out += ["", "Each scene's full report is in its directory (report.md, report.html, report.json).", "",
            "## Provenance", ""] + provenance.markdown(prov)
    return "\n".join(out) + "\n"


def write_suite(reports: list[dict], pics: list[dict], budget_text: str | None, out: Path) -> list[dict]:
    """A suite's reports as one output set: a directory per scene, suite.md and suite.json."""
    from . import provenance
    from .outset import OutputSet

    rows = suite_rows(reports)
    prov = reports[0].get("provenance") or provenance.record()
    prov = {**prov, "scenes": [s for r in reports for s in (r.get("provenance") or {}).get("scenes", [])]}
    with OutputSet(out, "budget", SUITE_FILES) as o:
        for rep, pic in zip(reports, pics):
            sub = o.path / rep["scene"]["name"]
            sub.mkdir()
            _write_report(sub, rep, pic)
        js = json.dumps({"budget": budget_text, "scenes": rows, "provenance": prov}, indent=1, default=float) + "\n"
        atomic_write(o.path / "suite.json", lambda f: f.write(js.encode()))
        md = suite_markdown(rows, budget_text, prov)
        atomic_write(o.path / "suite.md", lambda f: f.write(md.encode()))
        o.commit(prov)
    return rows
