"""RTL verification against golden vectors: `make rtl-test`, `python -m pyharness.rtl`.

Each datapath unit of rtl_model/verilog/ is run under Icarus Verilog through cocotb on the records
of a vector directory (docs/vectors.md): the host side here reads the manifest and the .hex files,
pairs each unit's inputs with the outputs the C model recorded, derives the unit's Verilog
parameters from the manifest's design point (never by hand: `python -m pyharness.rtl params`
prints them), and hands the job to the simulator side (pyharness/rtl_tb.py), which drives the
unit's valid/ready stream with random gaps and random back-pressure and checks every output in
order. A mismatch names the unit, the file, the record, the field, and the expected and actual
values. docs/rtl.md describes the modules, their ports and latencies, and how to swap one in.

    python -m pyharness.rtl test [--vec DIR] [--unit UNIT] [--dut FILE.v] [--waves]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VERILOG = ROOT / "rtl_model" / "verilog"
GOLDEN = ROOT / "vectors"
BUILD = ROOT / "build" / "rtl"

ROUNDS = {"trunc": 0, "half_up": 1, "half_even": 2}
DEPTH_FUNCS = {"less": 0, "lequal": 1, "greater": 2, "gequal": 3, "always": 4}


class RtlError(RuntimeError):
    """A vector directory or a unit the RTL harness cannot use; the message says why."""


# ---------------------------------------------------------------------------------------------
# vector files

class VectorSet:
    """A vector directory: its manifest and its records, decoded field by field."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        mpath = self.path / "manifest.json"
        from .inputs import read_regular

        if not mpath.exists() and not mpath.is_symlink():
            raise RtlError(f"{mpath}: no manifest: not a vector directory (spanfx vectors writes one)")
        try:
            self.manifest = json.loads(read_regular(mpath, "manifest", 64 << 20, RtlError))
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise RtlError(f"{mpath}: cannot read the manifest: {e}") from None
        self.design = self.manifest["design"]
        self.chip = self.manifest["chip"]
        self._cache: dict[str, list[dict]] = {}

    @property
    def name(self) -> str:
        return self.path.name

    def fields(self, file: str) -> list[dict]:
        return self.manifest["files"][file]["fields"]

    def records(self, file: str) -> list[dict]:
        if file in self._cache:
            return self._cache[file]
        meta = self.manifest["files"].get(file)
        if meta is None:
            raise RtlError(f"{self.path}: the manifest lists no {file}")
        from .inputs import read_regular

        try:
            limit = int(meta["records"]) * (int(meta["hex_digits"]) + 1)
        except (KeyError, TypeError, ValueError):
            raise RtlError(f"{self.path / 'manifest.json'}: files.{file}: expected records and hex_digits") from None
        data = read_regular(self.path / file, f"vector file ({meta['records']} records in the manifest)", limit,
                            RtlError)
        if hashlib.sha256(data).hexdigest() != meta["sha256"]:
            raise RtlError(f"{self.path / file}: sha256 differs from the manifest (altered or truncated)")
        widths = [(f["name"], int(f["bits"]), bool(f["signed"])) for f in meta["fields"]]
        out = []
        for line in data.decode().split():
            v = int(line, 16)
            rec = {}
            for name, bits, signed in reversed(widths):
                x = v & ((1 << bits) - 1)
                v >>= bits
                rec[name] = x - (1 << bits) if signed and x >> (bits - 1) else x
            out.append(rec)
        self._cache[file] = out
        return out


def signed_width(v: int) -> int:
    return max(1, (v if v >= 0 else ~v).bit_length() + 1)


# ---------------------------------------------------------------------------------------------
# jobs: a unit's parameters, its stimulus and the outputs it must give

@dataclass
class Job:
    unit: str                 # name of the check, e.g. "quant_gouraud"
    toplevel: str             # the module
    sources: list[str]        # file names in rtl_model/verilog (the toplevel's first)
    parameters: dict
    file: str                 # the vector file the expected outputs come from
    inputs: list[dict] = field(default_factory=list)   # per input transfer: {port: value}
    outputs: list[dict] = field(default_factory=list)  # per output transfer: {"out": {port: v}, "rec": k, "mask": {port: bits}}
    config: list[dict] = field(default_factory=list)  # writes before the stream: {"port": value, ...} per cycle
    tables: dict = field(default_factory=dict)        # $readmemh files the unit reads: name -> entries
    table_param: str = "TABLE"                         # the parameter that names the table file

    def to_json(self, timing: bool = False) -> dict:
        out = {"unit": self.unit, "file": self.file, "inputs": self.inputs, "outputs": self.outputs,
               "config": self.config}
        if timing:  # no gaps, no back-pressure: the unit's own latency and rate
            out.update(gap=0.0, ready=1.0)
        return out

    def pair(self, inp: dict, out: dict, rec: int, mask: dict | None = None) -> None:
        self.inputs.append(inp)
        self.outputs.append({"out": out, "rec": rec, **({"mask": mask} if mask else {})})


def _key(r: dict) -> tuple:
    return (r["prim"], r["row"], r["x"])


def _spans(vs: VectorSet) -> dict:
    """(prim, row, x, ch) -> the value at that pixel the units after the span DDA take: the
    adder's, or for a channel the perspective divider divides, the divider's (persp.hex)."""
    out = {(r["prim"], r["row"], r["x"], r["ch"]): r["value"] for r in vs.records("span_dda.hex")}
    out.update({(r["prim"], r["row"], r["x"], r["ch"]): r["a"] for r in vs.records("persp.hex")})
    return out


def _modes(vs: VectorSet) -> dict:
    return {r["prim"]: r["mode"] for r in vs.records("setup_in.hex")}


def quant_jobs(vs: VectorSet) -> list[Job]:
    """The output quantiser on every pixel write: Gouraud and flat pixels from their span DDA
    colour values, Phong ones from the shader's sums (pixels.hex is the result)."""
    d = vs.design
    modes = _modes(vs)
    pixels = vs.records("pixels.hex")
    span = _spans(vs)
    ncol = vs.chip["color_channels"]
    out = []
    gw = 1 + d["dda_int_bits"] + d["dda_frac_bits"]
    g = Job("quant_gouraud", "spanfx_quant", ["spanfx_quant.v"],
            {"W": gw, "F": d["dda_frac_bits"], "N": d["out_bits"], "ROUND": ROUNDS[d["out_round"]]}, "pixels.hex")
    shade = {_key(r): r for r in vs.records("shader_out.hex")}
    p = Job("quant_phong", "spanfx_quant", ["spanfx_quant.v"],
            {"W": 3 + d["shade_frac_bits"], "F": d["shade_frac_bits"], "N": d["out_bits"],
             "ROUND": ROUNDS[d["out_round"]]}, "pixels.hex")
    for k, px in enumerate(pixels):
        phong = modes[px["prim"]] == 2
        for c, name in enumerate("rgb"):
            src = c if ncol == 3 else 0
            if phong:
                v = shade[_key(px)][name if ncol == 3 else "r"]
                p.pair({"v": v}, {"code": px[name]}, k)
            else:
                v = span[(px["prim"], px["row"], px["x"], src)]
                g.pair({"v": v}, {"code": px[name]}, k)
    return [j for j in (g, p) if j.outputs]


def depth_jobs(vs: VectorSet) -> list[Job]:
    """The depth unit on every fragment that reached it: z from the primitive's last span DDA
    channel (colour accumulators for Gouraud and flat primitives, normal ones for Phong), the
    buffer's word before; z code and pass from depth.hex."""
    if not vs.chip["depth"]:
        return []
    d = vs.design
    B = _depth_bits(d)
    modes = _modes(vs)
    last = {}
    for r in vs.records("span_dda_in.hex"):
        k = (r["prim"], r["row"])
        last[k] = max(last.get(k, -1), r["ch"])
    span = _spans(vs)
    gw, pw = 1 + d["dda_int_bits"] + d["dda_frac_bits"], 1 + d["normal_dda_int_bits"] + d["normal_dda_frac_bits"]
    j = Job("depth", "spanfx_depth", ["spanfx_depth.v"],
            {"W": max(gw, pw), "RF": d["dda_frac_bits"], "RF_PHONG": d["normal_dda_frac_bits"], "B": B,
             "FUNC": DEPTH_FUNCS[d["depth_func"]]}, "depth.hex")
    for k, r in enumerate(vs.records("depth.hex")):
        z = span[(r["prim"], r["row"], r["x"], last[(r["prim"], r["row"])])]
        j.pair({"z": z, "old": r["old"], "phong": int(modes[r["prim"]] == 2)}, {"z": r["z"], "pass": r["pass"]}, k)
    return [j]


def span_dda_jobs(vs: VectorSet) -> list[Job]:
    """The span DDA on every span and channel: start, step, count and register width in
    (span_dda_in.hex), every pixel's register value out (span_dda.hex, channel-major)."""
    d = vs.design
    lanes = int(d["pixels_per_clock"])
    W = next(f["bits"] for f in vs.fields("span_dda.hex") if f["name"] == "value")
    j = Job("span_dda", "spanfx_span_dda", ["spanfx_span_dda.v"], {"W": W, "LANES": lanes, "CW": 16},
            "span_dda.hex")
    values = vs.records("span_dda.hex")
    k = 0
    for r in vs.records("span_dda_in.hex"):
        j.inputs.append({"start": r["start"], "step": r["step"], "count": r["count"], "w": r["w"]})
        for b in range(0, r["count"], lanes):
            n = min(lanes, r["count"] - b)
            word = 0
            for t in range(n):
                word |= (values[k + b + t]["value"] & ((1 << W) - 1)) << (W * t)
            j.outputs.append({"out": {"value": word, "last": int(b + lanes >= r["count"]),
                                      "lanes": (1 << n) - 1},
                              "rec": k + b, "mask": {"value": W * n}})
        k += r["count"]
    return [j] if j.inputs else []


NORM_METHODS = ("exact", "none", "taylor1", "taylor2", "lut", "lut_lerp", "lut_nr")


def norm_table(d: dict) -> list[int]:
    """The normaliser's table, from its definition (normalise.h): 3 2^(k-2) entries
    round(2^fr / sqrt(m)) at the midpoints m of the intervals [1/4 + j/2^k, 1/4 + (j+1)/2^k) (lut,
    lut_nr), or one more at their starts (lut_lerp); rounding half to even. Empty for the
    methods without one."""
    import math

    m, k, fr = d["norm_method"], d["norm_lut_bits"], d["norm_frac_bits"]
    if m not in ("lut", "lut_lerp", "lut_nr"):
        return []
    quarter = 1 << (k - 2)
    ends = m == "lut_lerp"
    return [round(math.ldexp(1.0, fr) / math.sqrt(math.ldexp(quarter + j + (0.0 if ends else 0.5), -k)))
            for j in range(3 * quarter + ends)]


def write_table(path: Path, values: list[int]) -> None:
    path.write_text("".join(f"{v:x}\n" for v in values) or "0\n")


def normalise_jobs(vs: VectorSet) -> list[Job]:
    """The normaliser on its unit-level vectors (unit_norm_vec.hex) and on every Phong pixel's
    vectors (normalise_in.hex to normalise_out.hex)."""
    d = vs.design
    if not vs.records("unit_norm_vec.hex") and not vs.records("normalise_in.hex"):
        return []
    WI = 1 + d["normal_dda_int_bits"] + d["normal_dda_frac_bits"]
    UW = d["unit_frac_bits"] + 2
    params = {"METHOD": NORM_METHODS.index(d["norm_method"]), "WI": WI, "FN": d["normal_dda_frac_bits"],
              "FS": d["norm_sq_frac_bits"], "FR": d["norm_frac_bits"], "FU": d["unit_frac_bits"],
              "K": d["norm_lut_bits"], "ITER": d["norm_nr_iterations"], "RND": ROUNDS[d["norm_round"]]}
    vec = lambda r, a, w: sum((r[a + c] & ((1 << w) - 1)) << (w * i) for i, c in enumerate("xyz"))
    out = []
    for name, fin, fout in (("normalise_unit", "unit_norm_vec.hex", "unit_norm_vec.hex"),
                            ("normalise", "normalise_in.hex", "normalise_out.hex")):
        ins, outs = vs.records(fin), vs.records(fout)
        if not ins:
            continue
        j = Job(name, "spanfx_normalise", ["spanfx_normalise.v", "spanfx_norm_exact.v", "spanfx_norm_front.v",
                                           "spanfx_norm_scale.v", "spanfx_rsqrt_series.v", "spanfx_rsqrt_lut.v",
                                           "spanfx_rsqrt_nr.v"], dict(params), fout,
                tables={"norm_lut.hex": norm_table(d)})
        for k, (a, b) in enumerate(zip(ins, outs)):
            j.pair({"n": vec(a, "n", WI)}, {"u": vec(b, "u", UW), "zero": b["zero"]}, k)
        out.append(j)
    return out


POWER_METHODS = ("exact", "lut", "lut_lerp", "squaring", "schlick")
WIDE = 62  # fraction bits of the exact power generator (power.h)


def power_exact(x: int, f: int, n: int) -> int:
    """x^n for x in uQ1.f, by the definition of power.h's exact method: square-and-multiply, the
    exponent's least significant bit first, on 62-bit fractions with every product truncated,
    rounded to nearest at f bits."""
    base, acc, m = x << (WIDE - f), 1 << WIDE, n
    while m > 0:
        if m & 1:
            acc = (acc * base) >> WIDE
        if m > 1:
            base = (base * base) >> WIDE
        m >>= 1
    return (acc + (1 << (WIDE - f - 1))) >> (WIDE - f)


def power_table(d: dict, n: int) -> list[int]:
    """The lut and lut_lerp table for exponent n: entry i = (i / 2^k)^n by the exact generator."""
    f, k = d["power_frac_bits"], d["power_lut_bits"]
    return [power_exact(i << (f - k), f, n) for i in range((1 << k) + 1)]


def power_jobs(vs: VectorSet) -> list[Job]:
    """The specular power unit on its unit-level vectors (unit_power.hex): every exponent of the
    scene's materials over its inputs; the table methods get one table bank per exponent."""
    d = vs.design
    recs = vs.records("unit_power.hex")
    if not recs:
        return []
    ns = sorted({r["n"] for r in recs})
    m = d["power_method"]
    j = Job("power", "spanfx_power", ["spanfx_power.v", "spanfx_power_chain.v"],
            {"METHOD": POWER_METHODS.index(m), "F": d["power_frac_bits"], "K": d["power_lut_bits"],
             "NB": max(ns).bit_length(), "BANKS": len(ns)}, "unit_power.hex")
    if m in ("lut", "lut_lerp"):
        for b, n in enumerate(ns):
            for i, v in enumerate(power_table(d, n)):
                j.config.append({"tbl_we": 1, "tbl_bank": b, "tbl_addr": i, "tbl_data": v})
    for k, r in enumerate(recs):
        j.pair({"x": r["x"], "n": r["n"], "bank": ns.index(r["n"])}, {"y": r["y"]}, k)
    return [j]


def recip_jobs(vs: VectorSet) -> list[Job]:
    """The reciprocal unit on its unit-level vectors (unit_recip.hex): a in, mantissa and shift
    out."""
    d = vs.design
    recs = vs.records("unit_recip.hex")
    j = Job("recip", "spanfx_recip", ["spanfx_recip.v"],
            {"METHOD": 0 if d["recip_method"] == "exact" else 1, "RF": d["recip_frac_bits"],
             "KS": d["recip_seed_bits"], "ITER": d["recip_iterations"]}, "unit_recip.hex")
    for k, r in enumerate(recs):
        j.pair({"a": r["a"]}, {"mant": r["mant"], "shift": r["shift"]}, k)
    return [j] if recs else []


def shader_jobs(vs: VectorSet) -> list[Job]:
    """The shader and its power units on every Phong pixel: the unit normal and the material in
    (shader_in.hex, and the interpolated lights' L and H from normalise_out.hex), the colour sums
    out (shader_out.hex); lights, materials and the power tables written first."""
    d = vs.design
    pix = vs.records("shader_in.hex")
    lights = vs.records("lights.hex")
    if not pix or not lights:
        return []
    params, config, interp = shader_setup(vs)
    fu = d["unit_frac_bits"]
    UW, OW = fu + 2, d["shade_frac_bits"] + 3
    j = Job("shader", "spanfx_shader", ["spanfx_shader.v", "spanfx_power.v", "spanfx_power_chain.v"], params,
            "shader_out.hex", config=config)
    vecs = {}
    for r in vs.records("normalise_out.hex"):
        vecs[(r["prim"], r["row"], r["x"], r["vec"])] = r
    pack = lambda r, a, w: sum((r[a + c] & ((1 << w) - 1)) << (w * i) for i, c in enumerate("xyz"))
    outs = vs.records("shader_out.hex")
    for k, (a, b) in enumerate(zip(pix, outs)):
        lw = hw = 0
        for t, light in enumerate(interp):
            key = (a["prim"], a["row"], a["x"])
            lw |= pack(vecs[key + (1 + 2 * t,)], "u", UW) << (3 * UW * light)
            hw |= pack(vecs[key + (2 + 2 * t,)], "u", UW) << (3 * UW * light)
        j.pair({"n": pack(a, "n", UW), "mat": a["material"], "l": lw, "h": hw},
               {"c": sum((b[ch] & ((1 << OW) - 1)) << (OW * i) for i, ch in enumerate("rgb"))}, k)
    return [j]


def shader_setup(vs: VectorSet) -> tuple[dict, list[dict], list[int]]:
    """The shader's parameters, its configuration writes (lights, materials, power tables) and the
    lights whose vectors are interpolated, from a vector set's lights.hex and materials.hex."""
    d = vs.design
    lights = vs.records("lights.hex")
    fu = d["unit_frac_bits"]
    UW = fu + 2
    NL = max(len(lights), 1)
    interp = [l["light"] for l in lights if l["interp"]]
    mats = {}
    for r in vs.records("materials.hex"):
        mats.setdefault(r["material"], {})[r["light"]] = r
    MATS = max(mats) + 1
    shin = [next(iter(mats[m].values()))["shininess"] if m in mats else 1 for m in range(MATS)]
    nb = max(max(shin).bit_length(), 1)
    words = 4 + 6 * NL
    params = {"NL": NL, "INTERP": sum(1 << k for k in interp), "MODEL": 1 if d["shade_model"] == "phong" else 0,
              "FU": fu, "PF": d["power_frac_bits"], "CI": d["color_int_bits"], "CF": d["color_frac_bits"],
              "FO": d["shade_frac_bits"], "RND": ROUNDS[d["shade_round"]], "MATS": MATS,
              "POWER_METHOD": POWER_METHODS.index(d["power_method"]), "K": d["power_lut_bits"], "NB": nb,
              "SPEC": int(any(r[f"spe_{c}"] for per in mats.values() for r in per.values() for c in "rgb")
                          or bool(d["force_power"])),
              "COLS": 1 if vs.chip["color_channels"] == 1 else 3}
    config = []
    for l in lights:
        for i, c in enumerate(("lx", "ly", "lz", "hx", "hy", "hz")):
            config.append({"light_we": 1, "light_addr": 6 * l["light"] + i, "light_data": l[c] & ((1 << UW) - 1)})
    for m, per in mats.items():
        any_l = next(iter(per.values()))
        for c, ch in enumerate("rgb"):
            config.append({"mat_we": 1, "mat_addr": m * words + c, "mat_data": any_l[f"amb_{ch}"]})
        for k, r in per.items():
            for c, ch in enumerate("rgb"):
                config.append({"mat_we": 1, "mat_addr": m * words + 3 + 6 * k + c, "mat_data": r[f"dif_{ch}"]})
                config.append({"mat_we": 1, "mat_addr": m * words + 6 + 6 * k + c, "mat_data": r[f"spe_{ch}"]})
        config.append({"mat_we": 1, "mat_addr": m * words + words - 1, "mat_data": shin[m]})
        if d["power_method"] in ("lut", "lut_lerp"):
            for i, v in enumerate(power_table(d, shin[m])):
                config.append({"tbl_we": 1, "tbl_bank": m, "tbl_addr": i, "tbl_data": v})
    return params, config, interp


def pixel_jobs(vs: VectorSet) -> list[Job]:
    """The whole per-pixel pipeline (spanfx_pixel_top): every span's inputs as the edge walker
    hands them over (span_dda_in.hex, with its primitive's mode and material from setup_in.hex),
    every framebuffer write out (pixels.hex, in order)."""
    d = vs.design
    spans_in = vs.records("span_dda_in.hex")
    # the pipeline's RTL runs from the span DDA to the framebuffer and has no perspective divider
    # between them (rtl_model/persp.h has no RTL): its units after the divider are tested on the
    # divider's outputs (quant_jobs, normalise_jobs)
    if not spans_in or d.get("interp") == "perspective":
        return []
    modes = {r["prim"]: (r["mode"], r["material"]) for r in vs.records("setup_in.hex")}
    phong = any(m == 2 for m, _ in modes.values())
    ncol, depth = vs.chip["color_channels"], int(vs.chip["depth"])
    W = next(f["bits"] for f in vs.fields("span_dda.hex") if f["name"] == "value")
    sp, config, interp = shader_setup(vs)
    NI = len(interp) if phong else 0
    nch = (3 + 6 * NI if phong and 3 + 6 * NI > ncol else ncol) + depth
    lp = {"FRAME_W": d["width"], "FRAME_H": d["height"], "NCOL": ncol, "NI": NI, "DEPTH": depth,
          "PHONG": int(phong), "W": W, "CDF": d["dda_frac_bits"], "NDF": d["normal_dda_frac_bits"],
          "NWI": 1 + d["normal_dda_int_bits"] + d["normal_dda_frac_bits"], "OB": d["out_bits"],
          "OROUND": ROUNDS[d["out_round"]], "NMETHOD": NORM_METHODS.index(d["norm_method"]),
          "FS": d["norm_sq_frac_bits"], "FR": d["norm_frac_bits"], "FU": d["unit_frac_bits"], "NK": d["norm_lut_bits"],
          "NITER": d["norm_nr_iterations"], "NRND": ROUNDS[d["norm_round"]], "NL": sp["NL"], "INTERP": sp["INTERP"],
          "MODEL": sp["MODEL"], "PF": sp["PF"], "CI": sp["CI"], "CF": sp["CF"], "FO": sp["FO"], "SRND": sp["RND"],
          "MATS": sp["MATS"], "PMETHOD": sp["POWER_METHOD"], "PK": sp["K"], "NB": sp["NB"], "SPEC": sp["SPEC"],
          "DB": _depth_bits(d),
          "DFUNC": DEPTH_FUNCS[d["depth_func"]]}
    j = Job("pixels", "spanfx_pixel_top",
            ["spanfx_pixel_top.v", "spanfx_normalise.v", "spanfx_norm_exact.v", "spanfx_norm_front.v",
             "spanfx_norm_scale.v", "spanfx_rsqrt_series.v", "spanfx_rsqrt_lut.v", "spanfx_rsqrt_nr.v",
             "spanfx_shader.v", "spanfx_power.v", "spanfx_power_chain.v", "spanfx_quant.v", "spanfx_depth.v"],
            lp, "pixels.hex", config=config if phong else [], tables={"norm_lut.hex": norm_table(d)},
            table_param="NTABLE")
    mask = (1 << W) - 1
    groups: dict = {}
    order = []
    for r in spans_in:
        k = (r["prim"], r["row"])
        if k not in groups:
            groups[k] = []
            order.append(k)
        groups[k].append(r)
    for k in order:
        g = groups[k]
        mode, mat = modes[k[0]]
        start = step = 0
        for r in g:
            slot = nch - 1 if depth and r["ch"] == len(g) - 1 else r["ch"]
            start |= (r["start"] & mask) << (W * slot)
            step |= (r["step"] & mask) << (W * slot)
        j.inputs.append({"prim": k[0], "row": k[1], "x0": g[0]["x0"], "count": g[0]["count"], "mode": mode,
                         "mat": mat, "w": g[0]["w"], "start": start, "step": step})
    for k, px in enumerate(vs.records("pixels.hex")):
        j.outputs.append({"out": {"prim": px["prim"], "row": px["row"], "x": px["x"], "r": px["r"], "g": px["g"],
                                  "b": px["b"]}, "rec": k})
    return [j]


def _depth_bits(d: dict) -> int:
    if d["depth_bits"] != "auto":
        return int(d["depth_bits"])
    return min(d["dda_frac_bits"], d["normal_dda_frac_bits"], 24)


def persp_jobs(vs: VectorSet) -> list[Job]:
    """The perspective divider (spanfx_persp, the exact method) on its unit-level vectors
    (unit_persp.hex: the exact divider of exact and subdivide) and, for the exact method, on
    every pixel and channel it divided (persp.hex), in the colour or the normal accumulators as
    the primitive's mode has them. The recip method has no RTL."""
    d = vs.design
    if d.get("interp") != "perspective" or d["persp_method"] == "recip":
        return []
    colour = {"DI": d["dda_int_bits"], "F": d["dda_frac_bits"]}
    jobs = []
    u = Job("persp_unit", "spanfx_persp", ["spanfx_persp.v"], colour, "unit_persp.hex")
    for k, r in enumerate(vs.records("unit_persp.hex")):
        u.pair({"aq": r["aq"], "q": r["q"]}, {"a": r["a"]}, k)
    jobs.append(u)
    if d["persp_method"] == "exact":
        modes = _modes(vs)
        g = Job("persp_gouraud", "spanfx_persp", ["spanfx_persp.v"], colour, "persp.hex")
        p = Job("persp_phong", "spanfx_persp", ["spanfx_persp.v"],
                {"DI": d["normal_dda_int_bits"], "F": d["normal_dda_frac_bits"]}, "persp.hex")
        for k, r in enumerate(vs.records("persp.hex")):
            (p if modes[r["prim"]] == 2 else g).pair({"aq": r["aq"], "q": r["q"]}, {"a": r["a"]}, k)
        jobs += [j for j in (g, p) if j.outputs]
    return [j for j in jobs if j.outputs]


UNITS = {"recip": recip_jobs, "span_dda": span_dda_jobs, "normalise": normalise_jobs, "power": power_jobs,
         "shader": shader_jobs, "quant": quant_jobs, "depth": depth_jobs, "pixels": pixel_jobs,
         "persp": persp_jobs}


def jobs_for(vs: VectorSet, unit: str | None = None) -> list[Job]:
    names = [unit] if unit else list(UNITS)
    for n in names:
        if n not in UNITS:
            raise RtlError(f"unknown unit {n!r}; the RTL units are {', '.join(UNITS)}")
    return [j for n in names for j in UNITS[n](vs)]


# ---------------------------------------------------------------------------------------------
# running

@dataclass
class Result:
    job: Job
    vec: str
    passed: bool
    items: int
    message: str
    cycles: int = 0
    seconds: float = 0.0
    latency: int = 0          # clocks from the first input taken to the first output (timing runs)
    interval: float = 0.0     # clocks between outputs over the run


def run_job(job: Job, vs: VectorSet, dut: Path | None = None, waves: bool = False, seed: int = 1,
            build_root: Path | None = None, timing: bool = False) -> Result:
    """Builds the job's unit under Icarus Verilog and runs the cocotb scoreboard on it."""
    import time

    from cocotb_tools.runner import get_results, get_runner

    if not shutil.which("iverilog"):
        raise RtlError("iverilog is not on PATH: `make tools` installs it (Debian package iverilog)")
    root = Path(build_root or BUILD) / vs.name / job.unit
    root.mkdir(parents=True, exist_ok=True)
    jobfile = root / "job.json"
    jobfile.write_text(json.dumps(job.to_json(timing)))
    (root / "params.json").write_text(json.dumps(job.parameters, indent=1) + "\n")
    report = root / "report.txt"
    report.unlink(missing_ok=True)
    params = dict(job.parameters)
    for name, values in job.tables.items():
        write_table(root / name, values)
        params[job.table_param] = f'"{root / name}"'
    sources = [VERILOG / s for s in job.sources]
    if dut is not None:
        sources[0] = Path(dut).resolve()
    t0 = time.perf_counter()
    runner = get_runner("icarus")
    try:
        runner.build(sources=sources, hdl_toplevel=job.toplevel, parameters=params, build_dir=root,
                     waves=waves, timescale=("1ns", "1ps"), always=True, log_file=root / "build.log")
    except RuntimeError:
        log = (root / "build.log").read_text() if (root / "build.log").exists() else ""
        return Result(job, vs.name, False, len(job.outputs), "the build failed: " + " / ".join(log.split("\n")[:4]))
    xml = root / "results.xml"
    try:
        # (under pytest the runner exits on a failing test; its results file and our report say why)
        runner.test(hdl_toplevel=job.toplevel, test_module="pyharness.rtl_tb", build_dir=root, test_dir=root,
                    waves=waves, seed=seed, log_file=root / "sim.log", results_xml=str(xml),
                    extra_env={"SPANFX_RTL_JOB": str(jobfile), "SPANFX_RTL_REPORT": str(report),
                               "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])})
    except SystemExit:
        pass
    try:
        _, failed = get_results(xml)
    except RuntimeError:
        failed = 1
    msg = report.read_text().strip() if report.exists() else ""
    cycles = latency = 0
    interval = 0.0
    if msg.startswith("PASS"):
        f = msg.split()
        cycles, latency, interval = int(f[1]), int(f[2]), float(f[3])
        msg = ""
    return Result(job, vs.name, failed == 0 and not msg, len(job.outputs), msg or ("" if failed == 0 else
                  f"the simulation failed: {root / 'sim.log'}"), cycles, time.perf_counter() - t0, latency, interval)


TIMING_KEYS = ("recip_latency", "recip_interval", "norm_latency", "norm_interval", "power_latency",
               "power_interval", "shader_latency", "fill")


def model_timing(vs: VectorSet) -> dict:
    """The C cycle model's timing of the chip a vector set's stream needs (spanfx_unit_timing),
    for the stream rebuilt from the set's scene and design."""
    import numpy as np

    from . import design as design_mod
    from . import native
    from .geometry import guard_band, screen_primitives
    from .scene import load_scene
    from .stream import quantise

    d = dict(vs.design)
    scene = load_scene(vs.manifest["scene"]["source"])
    ds = design_mod.to_struct(d)
    stream = quantise(d, screen_primitives(scene, d["width"], d["height"], guard_band(d), d["interp"]), ds)
    out = np.zeros(len(TIMING_KEYS), np.int64)
    native.lib().spanfx_unit_timing(ds, stream.c_view(), native.ptr(out))
    return dict(zip(TIMING_KEYS, (int(v) for v in out)))


def timing(vs: VectorSet, build_root: Path | None = None, sim: str = "icarus") -> list[dict]:
    """Each unit's latency and interval measured in the RTL (no gaps, no back-pressure) beside
    the cycle model's, for the units whose RTL the design builds (the pipelined ones)."""
    d = vs.design
    m = model_timing(vs)
    rows = []
    phong = any(r["mode"] == 2 for r in vs.records("setup_in.hex"))
    want = {"recip": ("recip_latency", "recip_interval"),
            "normalise": ("norm_latency", "norm_interval") if d["norm_pipelined"] else None,
            "power": ("power_latency", "power_interval") if d["power_pipelined"] and phong else None,
            "shader": ("shader_latency", None) if d["power_pipelined"] else None,
            "pixels": ("fill", None) if d["norm_pipelined"] and d["power_pipelined"] else None,
            "span_dda": None}
    for job in jobs_for(vs):
        if job.unit not in want or want[job.unit] is None:
            continue
        r = runner_for(sim)(job, vs, build_root=build_root, timing=True)
        lat_key, ii_key = want[job.unit]
        rows.append({"set": vs.name, "unit": job.unit, "passed": r.passed, "rtl_latency": r.latency,
                     "model_latency": m[lat_key], "rtl_interval": r.interval,
                     "model_interval": m[ii_key] if ii_key else 1})
    return rows


def golden_dirs() -> list[Path]:
    return sorted(p.parent for p in GOLDEN.glob("*/manifest.json"))


SIMULATORS = ("icarus", "verilator")


def runner_for(sim: str):
    """run_job of the simulator: Icarus Verilog under cocotb, or the compiled Verilator harness."""
    if sim == "icarus":
        return run_job
    if sim == "verilator":
        from . import rtl_verilator

        return rtl_verilator.run_job
    raise RtlError(f"unknown simulator {sim!r}; expected one of {', '.join(SIMULATORS)}")


def test(vec: list[Path], unit: str | None, dut: Path | None, waves: bool, out=sys.stdout, sim: str = "icarus") -> int:
    bad = 0
    rows = []
    run = runner_for(sim)
    for d in vec:
        vs = VectorSet(d)
        for job in jobs_for(vs, unit):
            r = run(job, vs, dut, waves)
            rows.append(r)
            status = "pass" if r.passed else "FAIL"
            rate = f" {r.items / r.seconds:9,.0f} items/s" if r.seconds > 0 else ""
            print(f"  {vs.name:28s} {job.unit:16s} {status} {r.items:7d} items {r.cycles:8d} cycles {r.seconds:6.1f} s"
                  f"{rate}", file=out, flush=True)
            if not r.passed:
                bad += 1
                print(f"    {r.message}", file=out, flush=True)
    print(f"spanfx rtl-test: {len(rows) - bad} of {len(rows)} unit runs pass on {len(vec)} vector sets ({sim})", file=out)
    return 1 if bad else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pyharness.rtl", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("test", help="run the RTL units on vector sets",
                       epilog="example: python -m pyharness.rtl test --vec vectors/highlight_lut_nr --unit normalise")
    t.add_argument("--vec", action="append", help="a vector directory (repeatable; default: every golden set)")
    t.add_argument("--unit", help=f"one unit ({', '.join(UNITS)}; default: all)")
    t.add_argument("--dut", help="a Verilog file that replaces the unit's module (same name and ports)")
    t.add_argument("--waves", action="store_true", help="dump waveforms (FST) into build/rtl/SET/UNIT/")
    t.add_argument("--sim", choices=SIMULATORS, default="icarus",
                   help="Icarus Verilog under cocotb (default), or Verilator (compiled: for large sets)")
    tm = sub.add_parser("timing", help="each unit's latency and interval in the RTL beside the cycle model's",
                        epilog="example: python -m pyharness.rtl timing --vec vectors/highlight_lut_nr")
    tm.add_argument("--vec", action="append", help="a vector directory (repeatable; default: every golden set)")
    tm.add_argument("--sim", choices=SIMULATORS, default="icarus")
    p = sub.add_parser("params", help="print a unit's Verilog parameters for a vector set",
                       epilog="example: python -m pyharness.rtl params vectors/quad_polygon quant")
    p.add_argument("vec")
    p.add_argument("unit")
    a = ap.parse_args(argv)
    try:
        if a.cmd == "params":
            for job in jobs_for(VectorSet(a.vec), a.unit):
                print(f"{job.unit}: {job.toplevel} " + " ".join(f"-P{job.toplevel}.{k}={v}" for k, v in
                                                                job.parameters.items()))
            return 0
        if a.cmd == "timing":
            print("| set | unit | RTL latency | model latency | RTL interval | model interval |")
            print("|---|---|---|---|---|---|")
            bad = 0
            for v in ([Path(x) for x in a.vec] if a.vec else golden_dirs()):
                for r in timing(VectorSet(v), sim=a.sim):
                    same = r["passed"] and r["rtl_latency"] == r["model_latency"] and (
                        r["unit"] == "pixels" or abs(r["rtl_interval"] - r["model_interval"]) < 1e-9)
                    bad += not same
                    print(f"| {r['set']} | {r['unit']} | {r['rtl_latency']} | {r['model_latency']} | "
                          f"{r['rtl_interval']:g} | {r['model_interval']:g} |" + ("" if same else " DIFFER"))
            return 1 if bad else 0
        if a.dut and not a.unit:
            raise RtlError("--dut replaces one unit's module: name it with --unit")
        vec = [Path(v) for v in a.vec] if a.vec else golden_dirs()
        return test(vec, a.unit, Path(a.dut) if a.dut else None, a.waves, sim=a.sim)
    except RtlError as e:
        print(f"spanfx rtl: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
