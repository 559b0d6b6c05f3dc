"""The normaliser table: what each square-root-free normalisation costs and what error it
leaves, as a function of the angle between two unit vertex normals.

Two unit normals n0, n1 at angle theta (symmetric about +z in the xz plane) are interpolated
linearly, N(t) = (1 - t) n0 + t n1, as the span DDA does; |N(t)| drops to cos(theta/2) at the
span midpoint t = 1/2 and to 0 at theta = 180 degrees. N(t) is rounded to the normal accumulator
format and normalised by the model's normaliser into N'; u = N/|N| is the exact unit normal.
The normaliser scales N, so N' keeps u's direction (up to rounding) and its error is in the
length |N'|:
  length_error  | |N'| - 1 |
  diffuse_lsb   the light 60 degrees from u (exact N.L = 1/2): |N'.L - 1/2| x 255, sensitive to a
                too long normal as much as to a too short one;
  specularN_lsb the half vector along u, the highlight's peak (exact (N.H)^n = 1):
                |min(1, N'.u)^n - 1| x 255, clamped at 1 as the shader clamps, so only a too
                short normal shows here (a too long one shows in the two columns above).
All in 8-bit output LSB. `midpoint` rows are at t = 1/2, `span` rows the largest error over 65
positions t in [0, 1]. At 180 degrees the midpoint normal is zero: the normaliser's degenerate
output (the zero vector, ambient only) gives 127.5 and 255 LSB there, flagged in `degenerate`.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from . import design as design_mod
from . import tables
from .units import normaliser_cost, normalise

ANGLES = tuple(range(0, 180, 5)) + (179, 180)
SPECULAR_N = (8, 32, 128)
T_SPAN = np.linspace(0.0, 1.0, 65)
COLUMNS = ["method", "norm_lut_bits", "norm_nr_iterations", "norm_frac_bits", "unit_frac_bits", "angle_deg", "where",
           "length_error", "diffuse_lsb"] + [f"specular{n}_lsb" for n in SPECULAR_N] + [
           "degenerate", "cycles_pipelined", "cycles_iterative", "rom_bits"]


def configurations() -> list[dict]:
    """The design variants the table covers (other fields at their defaults)."""
    out = [{"norm_method": "exact"}, {"norm_method": "none"}]
    for fr in (8, 12, 16):
        out += [{"norm_method": m, "norm_frac_bits": fr} for m in ("taylor1", "taylor2")]
        for k in (4, 6, 8):
            out += [{"norm_method": m, "norm_frac_bits": fr, "norm_lut_bits": k} for m in ("lut", "lut_lerp")]
    for fr in (12, 16):
        for k in (4, 6):
            out += [{"norm_method": "lut_nr", "norm_frac_bits": fr, "norm_lut_bits": k, "norm_nr_iterations": it}
                    for it in (1, 2)]
    return out


def interpolated(theta_deg: float, t: np.ndarray) -> np.ndarray:
    h = math.radians(theta_deg) / 2.0
    n0 = np.array([-math.sin(h), 0.0, math.cos(h)])
    n1 = np.array([math.sin(h), 0.0, math.cos(h)])
    return (1.0 - t)[:, None] * n0 + t[:, None] * n1


def errors(design: dict, theta_deg: float, t: np.ndarray) -> dict:
    """Per position t: length error and output errors of the model's normaliser."""
    N = interpolated(theta_deg, t)
    unit, _ = normalise(design, N)
    length = np.linalg.norm(N, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(length[:, None] > 0, N / np.where(length > 0, length, 1.0)[:, None], 0.0)
    x = np.einsum("ij,ij->i", unit, u)  # N'.u, 1 when exact
    out = {"length_error": np.abs(np.linalg.norm(unit, axis=1) - 1.0),
           "diffuse_lsb": np.abs(0.5 * x - 0.5) * 255.0,
           "degenerate": (np.abs(unit).sum(axis=1) == 0)}
    peak = np.clip(x, 0.0, 1.0)
    for n in SPECULAR_N:
        out[f"specular{n}_lsb"] = (1.0 - peak ** n) * 255.0
    return out


def build_rows() -> list[dict]:
    rows = []
    for cfg in configurations():
        d = design_mod.resolve(cfg)
        cost = normaliser_cost(d)
        for theta in ANGLES:
            mid = errors(d, theta, np.array([0.5]))
            span = errors(d, theta, T_SPAN)
            for where, e, pick in (("midpoint", mid, lambda a: a[0]), ("span", span, np.max)):
                row = {"method": d["norm_method"], "norm_lut_bits": d["norm_lut_bits"],
                       "norm_nr_iterations": d["norm_nr_iterations"], "norm_frac_bits": d["norm_frac_bits"],
                       "unit_frac_bits": d["unit_frac_bits"], "angle_deg": theta, "where": where}
                for k in COLUMNS[7:-3]:
                    row[k] = int(pick(e[k])) if k == "degenerate" else float(pick(e[k]))
                row.update(cost)
                rows.append(row)
    return rows


def uses_table(method: str) -> bool:
    return method.startswith("lut")


def label(row: dict) -> str:
    m = row["method"]
    if m in ("exact", "none"):
        return m
    s = f"{m} f{row['norm_frac_bits']}"
    if uses_table(m):
        s += f" k{row['norm_lut_bits']}"
    if m == "lut_nr":
        s += f" it{row['norm_nr_iterations']}"
    return s


def summary_markdown(rows: list[dict]) -> str:
    """A readable extract: span-maximum errors at a few angles for the 12-bit variants."""
    show = (0, 30, 60, 90, 120, 150, 179)
    pick = [r for r in rows if r["where"] == "span" and r["angle_deg"] in show and
            (r["method"] in ("exact", "none") or r["norm_frac_bits"] == 12)]
    by = {}
    for r in pick:
        by.setdefault(label(r), {})[r["angle_deg"]] = r
    out = io.StringIO()
    out.write("# Normaliser table (extract)\n\n")
    out.write("Largest error along a span between two unit normals at the given angle, 8-bit output LSB: "
              "diffuse / specular n=32. All rows of every variant are in normtable.csv.\n\n")
    out.write("| variant | cycles pipelined / iterative | ROM bits | " + " | ".join(f"{a} deg" for a in show) + " |\n")
    out.write("|---|---|---|" + "---|" * len(show) + "\n")
    for name, per in by.items():
        r0 = next(iter(per.values()))
        cells = []
        for a in show:
            r = per[a]
            cells.append(f"{r['diffuse_lsb']:.2f} / {r['specular32_lsb']:.2f}")
        out.write(f"| {name} | {r0['cycles_pipelined']} / {r0['cycles_iterative']} | {r0['rom_bits']} | "
                  + " | ".join(cells) + " |\n")
    return out.getvalue()


def figure(rows: list[dict]):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2), sharex=True)
    keys = ("diffuse_lsb", "specular32_lsb")
    titles = ("diffuse", "specular, n = 32")
    variants = {}
    for r in rows:
        if r["where"] != "span":
            continue
        if r["method"] not in ("exact", "none") and (r["norm_frac_bits"] != 12 or r["norm_lut_bits"] not in (4, 6)):
            continue
        variants.setdefault(label(r), []).append(r)
    methods = ("exact", "none", "taylor1", "taylor2", "lut", "lut_lerp", "lut_nr")
    colours = dict(zip(methods, ("black", "tab:grey", "tab:orange", "tab:red", "tab:purple", "tab:green", "tab:blue")))
    styles = ("-", "--", ":", "-.")
    seen: dict = {}
    for ax, key, title in zip(axes, keys, titles):
        for name, rs in variants.items():
            rs = sorted(rs, key=lambda r: r["angle_deg"])
            m = rs[0]["method"]
            style = styles[seen.setdefault(name, sum(1 for v in seen if v.split()[0] == m)) % len(styles)]
            ax.plot([r["angle_deg"] for r in rs], [max(r[key], 1e-3) for r in rs], label=name, linewidth=1.4,
                    color=colours[m], linestyle=style)
        ax.set_yscale("log")
        ax.set_xlabel("angle between the two vertex normals (degrees)")
        ax.set_ylabel("largest error along the span (8-bit LSB)")
        ax.set_title(title)
        ax.axhline(1.0, color="grey", linewidth=0.8, linestyle="--")
        ax.grid(True, which="both", alpha=0.3)
    axes[1].legend(fontsize=7, ncol=2)
    fig.suptitle("Square-root-free normalisers: error against the angle between vertex normals")
    return fig


FILES = tables.files("normtable")


def write(out: Path) -> list[dict]:
    """The table as one output set (tables.py)."""
    return tables.write(out, "normtable", COLUMNS, build_rows(), summary_markdown, figure, dpi=110)
