"""Two designs side by side: `spanfx compare A.toml B.toml SCENE... --out DIR`.

Per scene, both designs' figures against the reference (shading error, PSNR, FLIP, visibility
errors), their cycles and area, and the difference between their frames: how many pixels differ,
by how much (in output codes), as a picture (SCENE_diff.png, the error-map colours on |A - B|).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

FIGURES = (("max_abs_lsb", "max |error| (LSB)", "{}"), ("rms_lsb", "RMS (LSB)", "{:.4f}"),
           ("exact_fraction", "exact", "{:.3%}"), ("psnr_db", "PSNR (dB)", "{:.2f}"), ("flip_mean", "FLIP mean", "{:.5f}"),
           ("primitive_mismatch_pixels", "visibility pixels", "{:,}"), ("cycles_total", "cycles", "{:,}"),
           ("area_ge", "area (GE)", "{:,.0f}"))
FILES = ("compare.json", "compare.md", "*_diff.png")


def run(a: dict, b: dict, scenes: list[str], width=None, height=None, progress=None) -> list[dict]:
    from .render import frame_metrics, render

    say = progress or (lambda m: None)
    rows = []
    for sc in scenes:
        say(f"compare: {sc}")
        fa, fb = render(sc, a, width, height), render(sc, b, width, height)
        ma, mb = frame_metrics(fa), frame_metrics(fb)
        scale_a, scale_b = 2 ** fa.design["out_bits"] - 1, 2 ** fb.design["out_bits"] - 1
        # codes of different widths compare on A's scale
        ca = fa.model_rgb.astype(np.float64)
        cb = fb.model_rgb.astype(np.float64) * (scale_a / scale_b)
        drawn = (fa.model_id >= 0) | (fb.model_id >= 0)
        diff = np.where(drawn[:, :, None], np.abs(ca - cb), 0.0).max(axis=2)
        rows.append({"scene": Path(sc).stem, "a": {k: ma.get(k) for k, _, _ in FIGURES},
                     "b": {k: mb.get(k) for k, _, _ in FIGURES},
                     "pixels_differing": int((diff > 0).sum()), "pixels_drawn": int(drawn.sum()),
                     "max_code_difference": float(diff.max(initial=0)),
                     "coverage_differing": int(((fa.model_id >= 0) != (fb.model_id >= 0)).sum()),
                     "_diff": np.where(drawn, np.rint(diff), -1).astype(np.int64)})
    return rows


def markdown(rows: list[dict], names: tuple[str, str], prov: dict) -> str:
    from . import images, provenance

    a, b = names
    out = [f"# {a} against {b}", ""]
    for r in rows:
        out += [f"## {r['scene']}", "", f"| figure | {a} | {b} |", "|---|---|---|"]
        for k, label, fmt in FIGURES:
            va, vb = r["a"][k], r["b"][k]
            show = lambda v: "-" if v is None else fmt.format(v)
            out.append(f"| {label} | {show(va)} | {show(vb)} |")
        out += ["", f"The frames differ at {r['pixels_differing']:,} of {r['pixels_drawn']:,} drawn pixels, by up to "
                    f"{r['max_code_difference']:g} codes ({a}'s scale); coverage differs at {r['coverage_differing']:,}.",
                "", f"![{r['scene']}_diff.png]({r['scene']}_diff.png)", ""]
    out += ["Difference colours: " + ", ".join(f"{k}: rgb{tuple(v)}" for k, v in images.legend().items()
                                               if "covered" not in k) + ".", ""]
    out += ["## Provenance", ""] + provenance.markdown(prov)
    return "\n".join(out) + "\n"


def write(rows: list[dict], names: tuple[str, str], scenes, out: Path) -> None:
    from . import images, provenance
    from .outset import OutputSet
    from .scene import load_scene
    from .stream import atomic_write

    prov = provenance.record([load_scene(s) for s in scenes])
    with OutputSet(out, "compare", FILES) as o:
        for r in rows:
            images.write_error_map(o.path / f"{r['scene']}_diff.png", r["_diff"])
        body = {"a": names[0], "b": names[1], "scenes": [{k: v for k, v in r.items() if k != "_diff"} for r in rows],
                "provenance": prov}
        text = json.dumps(body, indent=1, default=float) + "\n"
        atomic_write(o.path / "compare.json", lambda f: f.write(text.encode()))
        md = markdown(rows, names, prov)
        atomic_write(o.path / "compare.md", lambda f: f.write(md.encode()))
        o.commit(prov)
