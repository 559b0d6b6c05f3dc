"""The perspective table: what each way of interpolating across a span costs and what error it
leaves, as a function of the depth ratio across the span.

A span of n pixels runs from a vertex at w to one at r w (r, the depth ratio, >= 1), with an
attribute going from 0 to 1 (a colour channel at full range). Perspective-correct, pixel k
(t = k / (n - 1)) has a(t) = t q1 / ((1 - t) q0 + t q1) with q0 = 1, q1 = 1 / r (the host's
per-primitive normalisation: the nearer end has q = 1). The model's divider (rtl_model/persp.h,
through spanfx_persp) takes a q and q from the colour accumulators, started and stepped as setup
and the span DDA do; `affine` is the same span interpolated in screen space, a(t) = t, which is
what a chip without the divider draws. Errors in 8-bit output LSB (x 255) against the exact a(t):
  max_lsb, mean_lsb   over the span's pixels
with the divider's busy cycles for the span, its pipeline depth and its area (the perspective
divider's parts alone, area.h) for a Gouraud chip of three channels at one pixel a clock.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from . import design as design_mod
from . import tables
from .units import persp_span

RATIOS = (1.0, 1.1, 1.25, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 32.0, 64.0, 100.0)
SPANS = (16, 64, 256)
COLUMNS = ["method", "persp_recip_frac_bits", "persp_recip_seed_bits", "persp_recip_iterations", "persp_span",
           "dda_frac_bits", "span_pixels", "depth_ratio", "max_lsb", "mean_lsb", "saturations", "cycles_span",
           "latency", "area_ge"]
FILES = tables.files("persptable")


def configurations() -> list[dict]:
    """The design variants the table covers (other fields at their defaults)."""
    out = [{"interp": "affine"}, {"interp": "perspective", "persp_method": "exact"}]
    for k, it in ((4, 0), (6, 0), (8, 0), (4, 1), (6, 1), (6, 2)):
        out.append({"interp": "perspective", "persp_method": "recip", "persp_recip_seed_bits": k,
                    "persp_recip_iterations": it})
    for n in (4, 8, 16, 32, 64):
        out.append({"interp": "perspective", "persp_method": "subdivide", "persp_span": n})
    return out


def label(row: dict) -> str:
    m = row["method"]
    if m == "recip":
        return f"recip k{row['persp_recip_seed_bits']} it{row['persp_recip_iterations']}"
    if m == "subdivide":
        return f"subdivide {row['persp_span']}"
    return m


def _area(d: dict) -> float:
    """GE of the divider for a Gouraud chip of three channels."""
    from .synth import default_chip, estimate

    if d["interp"] == "affine":
        return 0.0
    chip = default_chip(d, phong=False, specular=False, n_lights=0, max_shininess=1, depth=False, persp=True)
    return estimate(d, chip)["persp"]


def build_rows() -> list[dict]:
    rows = []
    for cfg in configurations():
        d = design_mod.resolve(cfg)
        area = _area(d)
        for n in SPANS:
            t = np.arange(n) / (n - 1)
            for r in RATIOS:
                q1 = 1.0 / r
                exact = t * q1 / ((1 - t) + t * q1)
                if d["interp"] == "affine":
                    got, sat, cyc, latency = t, 0, n, 0  # the span DDA alone, a pixel a clock
                else:
                    a, sat, cyc, latency = persp_span(d, np.zeros(1), np.ones(1), 1.0, q1, n)
                    got = a[0]
                e = np.abs(got - exact) * 255.0
                rows.append({"method": d["persp_method"] if d["interp"] == "perspective" else "affine",
                             "persp_recip_frac_bits": d["persp_recip_frac_bits"],
                             "persp_recip_seed_bits": d["persp_recip_seed_bits"],
                             "persp_recip_iterations": d["persp_recip_iterations"], "persp_span": d["persp_span"],
                             "dda_frac_bits": d["dda_frac_bits"], "span_pixels": n, "depth_ratio": r,
                             "max_lsb": float(e.max()), "mean_lsb": float(e.mean()), "saturations": sat,
                             "cycles_span": cyc, "latency": latency, "area_ge": round(area, 1)})
    return rows


def summary_markdown(rows: list[dict]) -> str:
    """A readable extract: the largest error over a 64-pixel span at a few depth ratios."""
    show = (1.0, 1.5, 2.0, 4.0, 8.0, 16.0, 100.0)
    by: dict = {}
    for r in rows:
        if r["span_pixels"] == 64 and r["depth_ratio"] in show:
            by.setdefault(label(r), {})[r["depth_ratio"]] = r
    out = io.StringIO()
    out.write("# Perspective table (extract)\n\n")
    out.write("Largest error over a 64-pixel span whose far end is `ratio` times deeper than its near end, an "
              "attribute from 0 to 1, 8-bit output LSB; the divider's cycles for the span, its pipeline depth and "
              "its area (Gouraud, three channels, one pixel a clock). Every span length and ratio is in "
              "persptable.csv.\n\n")
    out.write("| variant | cycles / span | latency | area GE | " + " | ".join(f"{g:g}x" for g in show) + " |\n")
    out.write("|---|---|---|---|" + "---|" * len(show) + "\n")
    for name, per in by.items():
        r0 = next(iter(per.values()))
        cells = [f"{per[g]['max_lsb']:.2f}" for g in show]
        out.write(f"| {name} | {r0['cycles_span']} | {r0['latency']} | {r0['area_ge']:,.0f} | " + " | ".join(cells)
                  + " |\n")
    return out.getvalue()


def figure(rows: list[dict]):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(SPANS), figsize=(15, 5), sharey=True)
    for ax, n in zip(axes, SPANS):
        variants: dict = {}
        for r in rows:
            if r["span_pixels"] == n:
                variants.setdefault(label(r), []).append(r)
        for name, rs in variants.items():
            rs = sorted(rs, key=lambda r: r["depth_ratio"])
            ax.plot([r["depth_ratio"] for r in rs], [max(r["max_lsb"], 1e-3) for r in rs], label=name,
                    linewidth=2.0 if name in ("affine", "exact") else 1.2,
                    color="black" if name == "affine" else None, linestyle="--" if name == "affine" else "-")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("depth ratio across the span (far w / near w)")
        ax.set_title(f"{n}-pixel span")
        ax.axhline(1.0, color="grey", linewidth=0.8, linestyle=":")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("largest error along the span (8-bit LSB)")
    axes[-1].legend(fontsize=7, ncol=2)
    fig.suptitle("Perspective-correct interpolation: error against the depth ratio across a span")
    return fig


def write(out: Path) -> list[dict]:
    """The table as one output set (tables.py)."""
    return tables.write(out, "persptable", COLUMNS, build_rows(), summary_markdown, figure, dpi=100)
