"""One pixel through the chip: `spanfx trace SCENE --pixel X,Y`.

The value at that pixel after every unit, in the model's fixed point (read from the traced
render, the golden-vector trace: span_dda, normalise, shader, depth and pixels records) and in
double beside it: the attribute interpolated exactly at the pixel centre from the stream's float
vertex values (screen-space barycentric, the reference's interpolation on a triangle), its
normalisation, and the reference's own colour and code. Each stage's difference is given in
output LSB (a colour difference times 2^n - 1; a unit vector's component difference likewise, its
order of effect on N.L), and the first stage where it passes half an LSB is where they part.
Under interp = perspective the span DDA carries a q and q (q: 1/w over the primitive's largest,
rtl_model/persp.h), shown against their exact planes, and the divider's a against the
perspective-correct attribute, the barycentrics weighted by q.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np


def _bary(px, py, xs, ys):
    (x0, x1, x2), (y0, y1, y2) = xs, ys
    den = (y1 - y2) * (x0 - x2) + (x2 - x1) * (y0 - y2)
    if den == 0:
        return None
    a = ((y1 - y2) * (px - x2) + (x2 - x1) * (py - y2)) / den
    b = ((y2 - y0) * (px - x2) + (x0 - x2) * (py - y2)) / den
    return np.array([a, b, 1 - a - b])


def trace(scene: str, overrides: dict, x: int, y: int, width=None, height=None) -> dict:
    from . import metrics, rtl, vectors
    from .render import render

    f = render(scene, overrides, width, height)
    d = f.design
    H, W = f.model_id.shape
    if not (0 <= x < W and 0 <= y < H):
        raise ValueError(f"--pixel {x},{y}: outside the {W}x{H} frame")
    p = int(f.model_id[y, x])
    out = {"scene": f.scene.name, "pixel": [x, y], "frame": [W, H], "primitive": p,
           "reference_primitive": int(f.ref_id[y, x]), "stages": []}
    if p < 0:
        out["why"] = "the model drew nothing here" + ("" if f.ref_id[y, x] < 0 else "; the reference did")
        return out
    s = f.stream
    mode = int(s.prim_shading[p])
    out["shading"] = {0: "flat", 1: "Gouraud", 2: "Phong"}.get(mode, str(mode))
    scale = float(2 ** d["out_bits"] - 1)
    with tempfile.TemporaryDirectory(prefix="spanfx-trace-") as tmp:
        vectors.write(scene, overrides, Path(tmp) / "v", width, height)
        vs = rtl.VectorSet(Path(tmp) / "v")

        def at(file, **match):
            if file not in vs.manifest["files"]:
                return []
            return [r for r in vs.records(file) if r["prim"] == p and r["row"] == y and r["x"] == x
                    and all(r[k] == v for k, v in match.items())]

        def frac(file, field):
            q = next(fl["q"] for fl in vs.fields(file) if fl["name"] == field)
            return int(q.split(".")[1]) if "." in q else 0

        a, b = int(s.prim_offsets[p]), int(s.prim_offsets[p + 1])
        xs = s.x[a:b].astype(np.float64)
        ys = s.y[a:b].astype(np.float64)
        lam = _bary(x + 0.5, y + 0.5, xs, ys) if b - a == 3 else None
        persp = d["interp"] == "perspective" and mode != 0
        from .stream import invw_normalised

        qn = invw_normalised(s.arrays["invw"], s.prim_offsets)[a:b]
        # the attributes' weights: screen-space, or perspective-correct (the reference's)
        wat = lam if lam is None or not persp else lam * qn / (lam @ qn)
        stages = out["stages"]
        # the span DDA: the accumulators at this pixel
        dda = sorted(at("span_dda.hex"), key=lambda r: r["ch"])
        if dda:
            fr = d["normal_dda_frac_bits"] if mode == 2 else d["dda_frac_bits"]
            model = [r["value"] / 2.0 ** fr for r in dda]
            attr = s.normal[a:b] if mode == 2 else s.color[a:b]
            what = "N" if mode == 2 else "colour"
            k = 3 if mode == 2 else vs.chip["color_channels"]
            dv = sorted(at("persp.hex"), key=lambda r: r["ch"])  # the divided channels, q after them
            if dv:
                exact = ((lam * qn) @ attr).tolist() + [float(lam @ qn)] if lam is not None else None
                stages.append({"stage": f"span_dda: {what} q, and q", "model": model[:k] + [model[len(dv)]],
                               "exact": exact[:k] + exact[-1:] if exact else None})
                stages.append({"stage": f"persp: {what} divided", "model": [r["a"] / 2.0 ** fr for r in dv][:k],
                               "exact": (wat @ attr).tolist()[:k] if lam is not None else None})
            else:
                exact = (lam @ attr).tolist() if lam is not None else None
                stages.append({"stage": f"span_dda: {what} interpolated", "model": model[:k],
                               "exact": exact[:k] if exact else None})
        if mode == 2:
            n_in = at("normalise_in.hex", vec=0)
            n_out = at("normalise_out.hex", vec=0)
            if n_out:
                fr = frac("normalise_out.hex", "ux")
                model = [n_out[0][c] / 2.0 ** fr for c in ("ux", "uy", "uz")]
                ex = None
                if lam is not None:
                    v = wat @ s.normal[a:b]
                    ex = (v / np.linalg.norm(v)).tolist()
                stages.append({"stage": "normalise: N' unit normal", "model": model, "exact": ex})
            sh = at("shader_out.hex")
            if sh:
                fr = frac("shader_out.hex", "r")
                stages.append({"stage": "shader: colour sum", "model": [sh[0][c] / 2.0 ** fr for c in "rgb"],
                               "exact": f.ref_rgb[y, x].tolist(), "exact_from": "the reference's colour"})
        dz = at("depth.hex")
        if dz:
            stages.append({"stage": "depth: z", "model": [dz[-1]["z"] / 2.0 ** frac("depth.hex", "z")],
                           "exact": None, "note": f"{len(dz)} fragment(s) here; the last {'passed' if dz[-1]['pass'] else 'failed'}"})
        px = at("pixels.hex")
        codes = f.model_rgb[y, x].tolist()
        _, ref_code = metrics.reference_codes(f.ref_rgb[y:y + 1, x:x + 1], d["out_bits"])
        stages.append({"stage": "output: code", "model": [float(c) for c in codes],
                       "exact": (f.ref_rgb[y, x] * scale).tolist(), "exact_from": "the reference's value, unrounded",
                       "reference_code": ref_code[0, 0].tolist(), "writes": len(px)})
    parted = None
    for st in stages:
        if st.get("exact") is None:
            st["diff_lsb"] = None
            continue
        mul = 1.0 if st["stage"].startswith("output") else scale
        st["diff_lsb"] = round(max(abs(m - e) for m, e in zip(st["model"], st["exact"])) * mul, 4)
        if parted is None and st["diff_lsb"] > 0.5:
            parted = st["stage"]
    out["parted_at"] = parted
    if lam is None:
        out["note"] = "a polygon: its exact attributes follow the scanline method, not shown here"
    return out


def text(t: dict) -> str:
    lines = [f"spanfx trace: {t['scene']} at pixel ({t['pixel'][0]}, {t['pixel'][1]}) of {t['frame'][0]}x{t['frame'][1]}"]
    if t["primitive"] < 0:
        return "\n".join(lines + [f"  {t['why']}"])
    lines.append(f"  primitive {t['primitive']} ({t['shading']})" + (
        "" if t["reference_primitive"] == t["primitive"] else f"; the reference drew primitive {t['reference_primitive']}"))
    for st in t["stages"]:
        fmt = lambda v: "[" + ", ".join(f"{x:.6f}" for x in v) + "]"
        ex = fmt(st["exact"]) if st.get("exact") is not None else "-"
        diff = f"{st['diff_lsb']:g} LSB" if st.get("diff_lsb") is not None else ""
        lines.append(f"  {st['stage']:<30} model {fmt(st['model'])}")
        lines.append(f"  {'':<30} exact {ex}  {diff}" + (f"  ({st['note']})" if st.get("note") else ""))
        if "reference_code" in st:
            lines.append(f"  {'':<30} reference code {st['reference_code']}")
    lines.append("  they part at: " + (t["parted_at"] or "nowhere (every stage within half an output LSB)"))
    if t.get("note"):
        lines.append(f"  note: {t['note']}")
    return "\n".join(lines)
