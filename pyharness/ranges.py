"""Register ranges and proposed word lengths: `spanfx ranges SCENE... --out DIR`.

What a fixed-point design tool does for a datapath, for the span engine:

1. **Ranges.** Every scene is rendered through the traced model (the golden-vector trace: the
   values at every unit boundary) with the wrap-around registers widened to their largest
   integer width, so that the values are the true ones, not wrapped. Each register's minimum,
   maximum and a histogram of its magnitudes by power of two (the leading one's bit position)
   are recorded, over all scenes.
2. **Events.** The design as given is rendered too; the first event of each kind (saturation,
   wrap) per unit is reported with its primitive, a pixel of it, the unit and the register.
3. **Integer bits.** For the wrap-around registers (the colour and normal accumulators, their
   plane origins, gradients and edge values) the proposal is the least integer width that holds
   every value seen, sQi.f with -2^i <= v < 2^i, plus a stated margin (--margin-bits, 1 by
   default: the scenes are samples, not a proof).
4. **Fraction bits.** From the a-priori per-pixel bound (pyharness/bounds.py), not from
   measurement: starting at every fraction field's widest value, the field whose narrowing
   saves the most area is narrowed one step at a time while the bound over every measured pixel
   of every scene stays within --bound-lsb. The bound is recomputed on the rendered frame's
   visibility, with the stream requantised when an input format changes.
5. **Check.** The proposal is written as a design file and rendered on every scene: its
   measured error, its bound and its events.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import numpy as np

from . import design as design_mod

INT_FIELDS = {"colour": "dda_int_bits", "normal": "normal_dda_int_bits"}
FRAC_FIELDS = ("color_frac_bits", "normal_frac_bits", "recip_frac_bits", "dda_frac_bits", "normal_dda_frac_bits",
               "norm_sq_frac_bits", "norm_frac_bits", "unit_frac_bits", "power_frac_bits", "shade_frac_bits")
FILES = ("ranges.json", "ranges.md", "proposal.toml")


class Reg:
    """One register's values over the scenes: extremes and a log2 histogram."""

    def __init__(self, name: str, unit: str, kind: str, frac: int):
        self.name, self.unit, self.kind, self.frac = name, unit, kind, frac
        self.lo, self.hi, self.n = math.inf, -math.inf, 0
        self.hist: dict[int, int] = {}

    def add(self, raw: np.ndarray) -> None:
        if raw.size == 0:
            return
        v = raw.astype(np.float64) / 2.0 ** self.frac
        self.lo, self.hi = min(self.lo, float(v.min())), max(self.hi, float(v.max()))
        self.n += int(v.size)
        mag = np.abs(v[v != 0])
        e, c = np.unique(np.floor(np.log2(mag)).astype(np.int64), return_counts=True)
        for k, n in zip(e.tolist(), c.tolist()):
            self.hist[k] = self.hist.get(k, 0) + n
        zeros = int((v == 0).sum())
        if zeros:
            self.hist[-999] = self.hist.get(-999, 0) + zeros

    def int_bits(self) -> int:
        """The least i >= 0 with -2^i <= v < 2^i for every value seen."""
        i = 0
        while self.n and not (-(2.0 ** i) <= self.lo and self.hi < 2.0 ** i):
            i += 1
        return i

    def to_json(self) -> dict:
        return {"register": self.name, "unit": self.unit, "kind": self.kind, "values": self.n,
                "min": None if not self.n else self.lo, "max": None if not self.n else self.hi,
                "int_bits_needed": self.int_bits() if self.n else None,
                "log2_histogram": {("zero" if k == -999 else str(k)): n for k, n in sorted(self.hist.items())}}


def _widened(d: dict) -> dict:
    return design_mod.resolve(d, {f: int(design_mod.fields()[f].max) for f in INT_FIELDS.values()})


def measure_ranges(scenes: list[str], overrides: dict, width, height, progress=None) -> tuple[dict, dict]:
    """The registers over every scene, at the design with its wrap-around registers widened."""
    from . import rtl, vectors
    from .render import resolve_design
    from .scene import load_scene

    say = progress or (lambda m: None)
    regs: dict[str, Reg] = {}
    excluded: list[dict] = []

    def reg(name, unit, kind, frac):
        if name not in regs:
            regs[name] = Reg(name, unit, kind, frac)
        return regs[name]

    for sc in scenes:
        say(f"ranges: {sc}")
        scene = load_scene(sc)
        d = _widened(resolve_design(scene, overrides, width, height))
        # primitives whose setup saturated even at the widest registers (slivers whose gradients
        # exceed any width): a counted event, left out of the ranges and reported
        from . import bounds as bounds_mod
        from .render import render

        wf = render(sc, {**overrides, **{f: d[f] for f in INT_FIELDS.values()}}, width, height)
        sat_bit = 1 << bounds_mod.UNITS.index("setup")
        saturated = set(np.nonzero(wf.prim_events.astype(np.int64) & sat_bit)[0].tolist())
        drawn = set(np.unique(wf.model_id[wf.model_id >= 0]).tolist())
        excluded.append({"scene": Path(sc).stem, "primitives": len(saturated),
                         "drawing_pixels": len(saturated & drawn)})
        with tempfile.TemporaryDirectory(prefix="spanfx-ranges-") as tmp:
            out = Path(tmp) / "v"
            vectors.write(sc, {**overrides, **{f: d[f] for f in INT_FIELDS.values()}}, out, width, height)
            vs = rtl.VectorSet(out)
            mode = {r["prim"]: r["mode"] for r in vs.records("setup_in.hex")}
            depth = bool(vs.chip["depth"])
            ncol = vs.chip["color_channels"]
            cf, nf = d["dda_frac_bits"], d["normal_dda_frac_bits"]

            def kind_of(prim, ch, nch_phong):
                if depth and ((mode[prim] == 2 and ch == nch_phong) or (mode[prim] != 2 and ch == ncol)):
                    return "z"
                return "normal" if mode[prim] == 2 else "colour"

            ni = len([r for r in vs.records("lights.hex") if r["interp"]])
            # z rides as the last channel: after the normals when the chip shades Phong
            nch_phong = max(3 + 6 * ni, ncol) if 2 in mode.values() else ncol
            for file, fields, unit, label in (("span_dda.hex", ("value",), "span_dda", "accumulator"),
                                              ("setup_attr_out.hex", ("c0",), "setup", "plane origin"),
                                              ("setup_attr_out.hex", ("gx", "gy"), "setup", "gradient"),
                                              ("edge_walk_attr.hex", ("value",), "edge_walk", "edge value")):
                rows = vs.records(file)
                by_kind: dict[str, list[int]] = {}
                for r in rows:
                    if r["prim"] in saturated:
                        continue
                    k = kind_of(r["prim"], r["ch"], nch_phong)
                    for fld in fields:
                        by_kind.setdefault(k, []).append(r[fld])
                for k, vals in by_kind.items():
                    frac = nf if k == "normal" else cf
                    reg(f"{unit} {label} ({k})", unit, k, frac).add(np.array(vals, np.int64))
            for file, fields, unit, name in (("normalise_in.hex", ("nx", "ny", "nz"), "normalise", "N in"),
                                             ("normalise_out.hex", ("ux", "uy", "uz"), "normalise", "N' out"),
                                             ("shader_out.hex", ("r", "g", "b"), "shader", "colour sum")):
                if file not in vs.manifest["files"]:
                    continue
                meta = {f["name"]: f for f in vs.fields(file)}
                q = meta[fields[0]]["q"]
                frac = int(q.split(".")[1]) if q.startswith(("sQ", "uQ")) and "." in q else 0
                rows = vs.records(file)
                vals = np.array([r[f] for r in rows for f in fields], np.int64)
                reg(f"{unit} {name}", unit, "fixed", frac).add(vals)
    return {k: r for k, r in regs.items()}, {"setup_saturated": excluded}


def first_events(frames: list) -> list[dict]:
    """Per scene and unit with events at the design as given: the counts by kind and the first
    primitive with one, a pixel it drew, and the register."""
    from . import bounds as bounds_mod

    register = {"input": "the boundary formats (vertex colours, normals)", "setup": "plane origins and gradients",
                "recip": "the reciprocal's mantissa", "span_dda": "the accumulators (wrap)",
                "edge_walk": "edge values", "normalise": "N.N and N' (clamps)", "shader": "dot products and the sum",
                "power": "x^n", "depth": "z", "output": "the output code (clamp)"}
    out = []
    for f in frames:
        units = bounds_mod.UNITS
        for k, u in enumerate(units):
            sat, wrap = int(f.counters["sat"].get(u, 0)), int(f.counters["wrap"].get(u, 0))
            if not (sat or wrap):
                continue
            prims = np.nonzero(f.prim_events.astype(np.int64) & (1 << k))[0] if f.prim_events is not None else []
            p = int(prims[0]) if len(prims) else None
            pix = None
            if p is not None:
                ys, xs = np.nonzero(f.model_id == p)
                pix = [int(xs[0]), int(ys[0])] if xs.size else None
            out.append({"scene": f.scene.name, "unit": u, "saturations": sat, "wraps": wrap, "first_primitive": p,
                        "pixel": pix, "register": register.get(u, u)})
    return out


class _BoundEval:
    """The largest a-priori bound (outside the N.L = 0 gate) over the scenes for a design, on
    each scene's rendered visibility; the stream requantised when an input format changes."""

    def __init__(self, frames):
        self.frames = frames
        self.cache: dict[str, float] = {}

    def __call__(self, d: dict) -> float:
        return max(self.per_scene(d))

    def per_scene(self, d: dict) -> list[float]:
        from . import bounds as bounds_mod
        from .geometry import guard_band, screen_primitives
        from .stream import quantise

        key = json.dumps(d, sort_keys=True)
        if key in self.cache:
            return self.cache[key]
        per = []
        for f in self.frames:
            dd = {**d, "width": f.design["width"], "height": f.design["height"]}
            dd = design_mod.resolve(dd)
            stream = f.stream
            if any(dd[k] != f.design[k] for k in ("color_frac_bits", "normal_frac_bits", "color_int_bits")):
                ds = design_mod.to_struct(dd)
                stream = quantise(dd, screen_primitives(f.scene, dd["width"], dd["height"], guard_band(dd)), ds)
                if stream.n_prims != f.stream.n_prims:
                    per.append(math.inf)
                    continue
            fb = bounds_mod.frame_bounds(dd, stream, f.model_id, f.ref_id, f.prim_events, f.shade_aux)
            ok = fb.measured & ~fb.excused & ~fb.gate
            b = fb.bound[ok]
            per.append(float(np.nanmax(b)) if b.size else 0.0)
        self.cache[key] = per
        return per


def propose_fractions(scenes, overrides, width, height, bound_lsb: float | None, start: dict, progress=None,
                      frames=None) -> dict:
    """Bisection per field on the a-priori bound (module docstring, step 4). bound_lsb None: each
    scene keeps the bound it has at the start design."""
    from . import metrics
    from .render import resolve_design
    from .scene import load_scene

    say = progress or (lambda m: None)
    from .render import render

    ev = _BoundEval(frames or [render(sc, overrides, width, height) for sc in scenes])
    fields = design_mod.fields()
    cur = {k: int(fields[k].max) for k in FRAC_FIELDS}
    base = dict(start)
    scene0 = load_scene(scenes[0])

    def valid(vals):
        try:
            return design_mod.resolve(resolve_design(scene0, {**base, **vals}, width, height))
        except design_mod.DesignError:
            return None

    def area(d):
        return metrics.area_figures(design_mod.to_struct(d), ev.frames[0].stream)["area_ge"]

    d0 = valid(cur)
    ds = valid({})
    targets = ([math.ceil(b * 1000) / 1000 for b in ev.per_scene(ds)] if bound_lsb is None
               else [bound_lsb] * len(scenes))

    def holds(d):
        return d is not None and all(b <= t for b, t in zip(ev.per_scene(d), targets))

    if holds(ds):
        # the design keeps the bound already: narrow from it, so the proposal never costs more
        cur = {k: int(ds[k]) for k in FRAC_FIELDS}
        d0 = ds
    if d0 is None or not holds(d0):
        return {"design": None, "bound_lsb": None if d0 is None else ev(d0), "targets": targets,
                "why": "even the widest fraction bits exceed the bound" if d0 is not None else "no valid widest design"}
    # the fields in the order of the area one bit of each costs at the widest design, dearest
    # first; each narrowed by bisection to the least value that keeps the bound, the others as
    # they stand; two passes, as narrowing one leaves less room for the next
    a0 = area(d0)
    cost = {}
    for k in FRAC_FIELDS:
        step = 2 if k == "norm_sq_frac_bits" else 1
        dn = valid({**cur, k: cur[k] - step})
        cost[k] = a0 - area(dn) if dn is not None else 0.0
    order = sorted(FRAC_FIELDS, key=lambda k: -cost[k])
    for _ in range(2):
        for k in order:
            step = 2 if k == "norm_sq_frac_bits" else 1
            vals = list(range(cur[k], int(fields[k].min) - 1, -step))  # vals[0] holds
            L, R = 0, len(vals) - 1
            while L < R:  # the bound grows as a field narrows: the last value that holds
                M = (L + R + 1) // 2
                if holds(valid({**cur, k: vals[M]})):
                    L = M
                else:
                    R = M - 1
            hi = vals[L]
            if hi != cur[k]:
                say(f"fractions: {k} -> {hi}")
            cur = {**cur, k: hi}
    d = valid(cur)
    return {"design": {k: cur[k] for k in FRAC_FIELDS}, "bound_lsb": round(ev(d), 4),
            "bounds_per_scene": [round(b, 4) for b in ev.per_scene(d)], "targets": targets, "order": order,
            "evaluations": len(ev.cache)}


def run(scenes: list[str], overrides: dict, width=None, height=None, margin_bits: int = 1, bound_lsb: float | None = None,
        progress=None) -> dict:
    from . import metrics
    from .render import frame_metrics, render, resolve_design
    from .scene import load_scene

    say = progress or (lambda m: None)
    regs, left_out = measure_ranges(scenes, overrides, width, height, progress)
    # the design as given, rendered once: its events, the visibility the bounds are computed on,
    # and the area the proposal is compared with
    frames = [render(sc, overrides, width, height) for sc in scenes]
    events = first_events(frames)
    # integer bits: the widest need of each field's registers, plus the margin
    ints = {}
    for kind, field in INT_FIELDS.items():
        need = [r.int_bits() for r in regs.values() if r.kind == kind and r.n]
        if need:
            lo, hi = design_mod.fields()[field].min, design_mod.fields()[field].max
            ints[field] = {"needed": max(need), "proposed": int(min(hi, max(lo, max(need) + margin_bits))),
                           "registers": [r.name for r in regs.values() if r.kind == kind and r.n]}
    say("fraction bits from the bounds")
    fr = propose_fractions(scenes, overrides, width, height, bound_lsb,
                           {**overrides, **{f: v["proposed"] for f, v in ints.items()}}, progress, frames)
    proposal = dict(overrides)
    proposal.update({f: v["proposed"] for f, v in ints.items()})
    if fr["design"]:
        proposal.update(fr["design"])
    # the check: the proposal rendered on every scene
    check = []
    for sc, fd in zip(scenes, frames):
        say(f"check: {sc}")
        f = render(sc, proposal, width, height)
        m = frame_metrics(f, flip=False)
        check.append({"scene": Path(sc).stem, "max_abs_lsb": m["max_abs_lsb"], "rms_lsb": m["rms_lsb"],
                      "exact_fraction": m["exact_fraction"], "bound_max_lsb": m["bound"]["max_lsb_outside_gate"],
                      "silent_error_pixels": m["silent_error_pixels"],
                      "wraps": {u: v for u, v in m["wrap_events"].items() if v},
                      "saturations": {u: v for u, v in m["saturation_events"].items() if v},
                      "area_ge": m["area_ge"], "cycles_total": m["cycles_total"],
                      "design_area_ge": metrics.area_figures(design_mod.to_struct(fd.design), fd.stream)["area_ge"]})
    d0 = resolve_design(load_scene(scenes[0]), overrides, width, height)
    return {"scenes": [Path(s).stem for s in scenes], "width": width, "height": height, "margin_bits": margin_bits,
            "bound_lsb_target": bound_lsb, "left_out": left_out, "registers": [r.to_json() for r in regs.values()], "first_events": events,
            "integer_bits": ints, "fraction_bits": fr, "proposal": proposal,
            "design": {k: d0[k] for k in list(INT_FIELDS.values()) + list(FRAC_FIELDS)}, "check": check}


def markdown(r: dict, prov: dict) -> str:
    from . import provenance

    out = [f"# Register ranges and proposed word lengths: {', '.join(r['scenes'])}", "",
           f"Integer bits: the least that hold every value seen, plus a margin of {r['margin_bits']} bit(s). "
           "Fraction bits: the narrowest whose a-priori bound stays within "
           + (f"{r['bound_lsb_target']:g} LSB" if r["bound_lsb_target"] is not None else
              "the design's own bound on each scene (" + ", ".join(f"{s} {t:g} LSB" for s, t in
                                                                  zip(r["scenes"], r["fraction_bits"]["targets"])) + ")")
           + " on every measured pixel (outside the N.L = 0 gate).", "",
           "## Registers", "", "| register | unit | values | min | max | integer bits needed |", "|---|---|---|---|---|---|"]
    for g in r["registers"]:
        out.append(f"| {g['register']} | {g['unit']} | {g['values']:,} | {g['min']:.6g} | {g['max']:.6g} | "
                   f"{g['int_bits_needed']} |" if g["values"] else f"| {g['register']} | {g['unit']} | 0 | - | - | - |")
    lo = [e for e in r.get("left_out", {}).get("setup_saturated", []) if e["primitives"]]
    if lo:
        out += ["", "Left out of the ranges: the values of primitives whose setup saturates even at the widest "
                    "registers (a counted event: " + "; ".join(f"{e['scene']}: {e['primitives']} primitive{'s' if e['primitives'] != 1 else ''}, "
                                                            f"{e['drawing_pixels']} of them drawing a pixel" for e in lo) + ")."]
    out += ["", "## First events at the design as given", ""]
    if r["first_events"]:
        out += ["| scene | unit | saturations | wraps | first primitive | a pixel of it | register |", "|---|---|---|---|---|---|---|"]
        for e in r["first_events"]:
            out.append(f"| {e['scene']} | {e['unit']} | {e['saturations']:,} | {e['wraps']:,} | {e['first_primitive']} | "
                       f"{e['pixel']} | {e['register']} |")
    else:
        out.append("None: no unit saturated or wrapped on these scenes.")
    out += ["", "## Proposal", "", "| field | design | proposed | why |", "|---|---|---|---|"]
    for f, v in r["integer_bits"].items():
        out.append(f"| {f} | {r['design'][f]} | {v['proposed']} | needs {v['needed']} (+{r['margin_bits']} margin) |")
    fr = r["fraction_bits"]
    if fr["design"]:
        bounds = ", ".join(f"{b:g}" for b in fr["bounds_per_scene"]) + " LSB"
        changed = {f: v for f, v in fr["design"].items() if v != r["design"][f]}
        for f, v in changed.items():
            out.append(f"| {f} | {r['design'][f]} | {v} | the bounds at the proposal: {bounds} |")
        same = [f for f in fr["design"] if f not in changed]
        if same:
            out.append(f"| {', '.join(same)} | as the design | unchanged | one bit narrower breaks a scene's bound |")
    else:
        out.append(f"| fraction bits | - | - | {fr['why']} |")
    out += ["", "## Check: the proposal rendered", "",
            "| scene | max LSB | RMS | exact | bound | silent pixels | wraps | saturations | area GE (the design's) | cycles |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for c in r["check"]:
        out.append(f"| {c['scene']} | {c['max_abs_lsb']} | {c['rms_lsb']:.4f} | {100 * c['exact_fraction']:.2f} % | "
                   f"{c['bound_max_lsb']} | {c['silent_error_pixels']} | {c['wraps'] or '-'} | {c['saturations'] or '-'} | "
                   f"{c['area_ge']:,.0f} ({c['design_area_ge']:,.0f}) | {c['cycles_total']:,} |")
    out += ["", "## Provenance", ""] + provenance.markdown(prov)
    return "\n".join(out) + "\n"


def write(r: dict, out: Path) -> None:
    from . import provenance
    from .outset import OutputSet
    from .scene import load_scene
    from .stream import atomic_write
    from .sweep import write_design_file

    prov = provenance.record([load_scene(s) for s in r["scenes_refs"]])
    body = {k: v for k, v in r.items() if k != "scenes_refs"} | {"provenance": prov}
    with OutputSet(out, "ranges", FILES) as o:
        text = json.dumps(body, indent=1, default=float) + "\n"
        atomic_write(o.path / "ranges.json", lambda f: f.write(text.encode()))
        md = markdown(body, prov)
        atomic_write(o.path / "ranges.md", lambda f: f.write(md.encode()))
        write_design_file(r["proposal"], o.path / "proposal.toml",
                          {"from": f"spanfx ranges over {', '.join(r['scenes'])}",
                           "integer margin": f"{r['margin_bits']} bit(s)",
                           "bound target": "each scene's own" if r["bound_lsb_target"] is None else
                           f"{r['bound_lsb_target']:g} LSB"})
        o.commit(prov)
