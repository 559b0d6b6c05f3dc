"""Area synthesized: the chip's RTL units through Yosys to a generic gate library.

`spanfx area DESIGN.toml --synth` and sweeps and budgets with `area_source = "synth"` read their
area from here. The chip a stream needs (presence.h, read through spanfx_chip_units) is a list of
RTL unit configurations, each a module of rtl_model/verilog/ with its parameters and how many of
it the chip holds (a span DDA per channel and lane, a normaliser per vector and lane, a power
unit per light and lane, a quantiser per colour channel and lane). Each distinct configuration
is synthesized once and cached in build/synth/ under a key of its module, parameters, tables,
sources and script, so that a sweep synthesizes every distinct unit once.

The flow (SCRIPT): Yosys's generic `synth` without ABC, flip-flops legalised to plain D
flip-flops (enables, resets and set logic become gates), then ABC to two-input NAND and NOR
gates and inverters, `stat` for the cells and `ltp -noff` for the logic depth (the longest
combinational path, in gates). Gate equivalents weigh the cells by their area relative to a
two-input NAND in the Nangate 45 nm Open Cell Library's X1 cells (GATE_GE): NAND2 and NOR2 1,
INV 2/3, DFF 17/3. A unit that holds another as a separate block (the shader's power units) has
it kept as a hierarchy cell and reported under its own unit.

    python -m pyharness.synth DESIGN.toml [--scene NAME]   (or: spanfx area DESIGN.toml --synth)
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from . import rtl

ROOT = Path(__file__).resolve().parent.parent
CACHE = ROOT / "build" / "synth"

GATE_GE = {"$_NAND_": 1.0, "$_NOR_": 1.0, "$_NOT_": 2.0 / 3.0, "$_DFF_P_": 17.0 / 3.0}

SCRIPT = """\
read_verilog {sources}
chparam {chparams} {top}
hierarchy -check -top {top}
{keep}
synth -noabc -flatten
dfflegalize -cell $_DFF_P_ 01
abc -g cmos2
opt_clean -purge
tee -o stat.txt stat
flatten
tee -o ltp.txt ltp -noff
"""
SCRIPT_VERSION = 1

NORM_SOURCES = ["spanfx_normalise.v", "spanfx_norm_exact.v", "spanfx_norm_front.v", "spanfx_norm_scale.v",
                "spanfx_rsqrt_series.v", "spanfx_rsqrt_lut.v", "spanfx_rsqrt_nr.v"]
POWER_SOURCES = ["spanfx_power.v", "spanfx_power_chain.v"]


class SynthError(RuntimeError):
    """Yosys is missing or failed; the message says why and where its log is."""


@dataclass(frozen=True)
class UnitConfig:
    """One RTL module at one set of parameters: what is synthesized and cached."""
    module: str
    sources: tuple
    params: tuple                  # ((name, value), ...) sorted
    tables: tuple = ()             # ((file name, (entries...)), ...) for $readmemh
    keep: tuple = ()               # modules kept as separate blocks (their area is another unit's)
    abc_fast: bool = False         # ABC's fast script (FAST_ABC)

    def key(self) -> str:
        h = hashlib.sha256()
        h.update(json.dumps([self.module, list(self.params), [list(t) for t in self.tables], list(self.keep),
                             SCRIPT, SCRIPT_VERSION, GATE_GE] + (["abc -fast"] if self.abc_fast else [])).encode())
        for s in self.sources:
            h.update((rtl.VERILOG / s).read_bytes())
        return h.hexdigest()[:20]

    def label(self) -> str:
        return f"{self.module} " + " ".join(f"{k}={v}" for k, v in self.params)


@dataclass
class UnitHw:
    """A chip unit as RTL: configurations and how many of each the chip holds."""
    unit: str
    parts: list = field(default_factory=list)   # [(UnitConfig, count, role)]
    missing: str = ""                           # why part of this unit has no RTL (then no synthesized area)


# The exact normaliser and the exact power unit run to hundreds of thousands of gates (a
# combinational divide and square root; 62-bit square-and-multiply), which ABC's full script
# takes hours over: they get its fast script, a few per cent larger (docs/rtl.md).
FAST_ABC = {("spanfx_normalise", "METHOD", 0), ("spanfx_power", "METHOD", 0)}


def _cfg(module: str, sources: list, params: dict, tables: dict | None = None, keep: tuple = ()) -> UnitConfig:
    fast = any(module == m and params.get(k) == v for m, k, v in FAST_ABC)
    return UnitConfig(module, tuple(sources), tuple(sorted(params.items())),
                      tuple(sorted((k, tuple(v)) for k, v in (tables or {}).items())), keep, fast)


# ---------------------------------------------------------------------------------------------
# the chip as RTL units

@dataclass
class Chip:
    """The chip a stream needs (presence.h): what spanfx_chip_units reports."""
    coord_bits: int
    interpolated: bool
    phong: bool
    specular: bool
    interp_lights: int
    n_lights: int
    max_shininess: int
    depth: bool
    color_channels: int
    persp: bool = False  # the perspective divider (no RTL: estimate only)

    @classmethod
    def of(cls, design_struct, stream) -> "Chip":
        import ctypes

        from . import native

        out = (ctypes.c_int * CHIP_FIELDS)()
        native.lib().spanfx_chip_units(design_struct, stream.c_view(), out)
        v = list(out)
        return cls(v[0], bool(v[1]), bool(v[2]), bool(v[3]), v[4], v[5], v[6], bool(v[7]), v[9], bool(v[11]))


def chip_units(d: dict, c: Chip) -> list[UnitHw]:
    """The RTL of every chip unit the area model counts, for design d and chip c. Setup (but for
    its reciprocal) and the edge walker have no RTL: they are not listed."""
    lanes = int(d["pixels_per_clock"])
    wc = 1 + c.coord_bits + d["subpixel_bits"] + 1
    wcol = 1 + d["dda_int_bits"] + d["dda_frac_bits"]
    wnrm = 1 + d["normal_dda_int_bits"] + d["normal_dda_frac_bits"]
    ni = c.interp_lights if c.phong else 0
    units = []
    if c.interpolated:
        units.append(UnitHw("recip", [(_cfg("spanfx_recip", ["spanfx_recip.v"],
                                            {"METHOD": 0 if d["recip_method"] == "exact" else 1,
                                             "RF": d["recip_frac_bits"], "KS": d["recip_seed_bits"],
                                             "ITER": d["recip_iterations"], "AW": min(62, 2 * wc + 2)}), 1,
                                       "reciprocal")]))
    # the span DDA: one register width for every channel (the widest), a channel per colour, or
    # per normal and light-vector component on a Phong chip, and z
    W = max(wcol, wnrm) if c.phong else wcol
    nch = (max(3 + 6 * ni, c.color_channels) if c.phong else c.color_channels) + int(c.depth)
    cw = max(2, int(d["width"]).bit_length() + 1)
    units.append(UnitHw("span_dda", [(_cfg("spanfx_span_dda", ["spanfx_span_dda.v"],
                                           {"W": W, "LANES": lanes, "CW": cw}), nch, "channel")]))
    if c.phong:
        u = UnitHw("normalise")
        if d["norm_pipelined"]:
            table = rtl.norm_table(d)
            u.parts.append((_cfg("spanfx_normalise", NORM_SOURCES,
                                 {"METHOD": rtl.NORM_METHODS.index(d["norm_method"]), "WI": wnrm,
                                  "FN": d["normal_dda_frac_bits"], "FS": d["norm_sq_frac_bits"],
                                  "FR": d["norm_frac_bits"], "FU": d["unit_frac_bits"], "K": d["norm_lut_bits"],
                                  "ITER": d["norm_nr_iterations"], "RND": rtl.ROUNDS[d["norm_round"]]},
                                 {"norm_lut.hex": table}), (1 + 2 * ni) * lanes, "vector"))
        else:
            u.missing = "the iterative normaliser (norm_pipelined false) has no RTL (docs/rtl.md)"
        units.append(u)
        nl = max(c.n_lights, 1)
        nb = max(int(c.max_shininess).bit_length(), 1)
        pm = rtl.POWER_METHODS.index(d["power_method"])
        units.append(UnitHw("shader", [(_cfg("spanfx_shader", ["spanfx_shader.v"] + POWER_SOURCES,
                                             {"NL": nl, "INTERP": (1 << ni) - 1,
                                              "MODEL": 1 if d["shade_model"] == "phong" else 0,
                                              "FU": d["unit_frac_bits"], "PF": d["power_frac_bits"],
                                              "CI": d["color_int_bits"], "CF": d["color_frac_bits"],
                                              "FO": d["shade_frac_bits"], "RND": rtl.ROUNDS[d["shade_round"]],
                                              "MATS": 1, "POWER_METHOD": pm, "K": d["power_lut_bits"], "NB": nb,
                                              "SPEC": int(c.specular),
                                              # COLS only when not the module's default 3: the
                                              # configurations synthesized before keep their keys
                                              **({"COLS": 1} if c.color_channels == 1 else {})},
                                             keep=("spanfx_power",)), lanes, "lane")]))
        if c.specular:
            u = UnitHw("power")
            if d["power_pipelined"]:
                u.parts.append((_cfg("spanfx_power", POWER_SOURCES,
                                     {"METHOD": pm, "F": d["power_frac_bits"], "K": d["power_lut_bits"], "NB": nb,
                                      "BANKS": 1}), nl * lanes, "light"))
            else:
                u.missing = "the iterative power unit (power_pipelined false) has no RTL (docs/rtl.md)"
            units.append(u)
    if c.depth:
        units.append(UnitHw("depth", [(_cfg("spanfx_depth", ["spanfx_depth.v"],
                                            {"W": W, "RF": d["dda_frac_bits"], "RF_PHONG": d["normal_dda_frac_bits"],
                                             "B": rtl._depth_bits(d), "FUNC": rtl.DEPTH_FUNCS[d["depth_func"]]}),
                                       lanes, "lane")]))
    qw, qf = (d["shade_frac_bits"] + 3, d["shade_frac_bits"]) if c.phong else (W, d["dda_frac_bits"])
    units.append(UnitHw("output", [(_cfg("spanfx_quant", ["spanfx_quant.v"],
                                         {"W": qw, "F": qf, "N": d["out_bits"], "ROUND": rtl.ROUNDS[d["out_round"]]}),
                                    c.color_channels * lanes, "channel")]))
    return units


# ---------------------------------------------------------------------------------------------
# synthesis

def yosys_path() -> str:
    y = shutil.which("yosys")
    if not y:
        raise SynthError("yosys is not on PATH: `make tools` installs it (Debian package yosys)")
    return y


def _param_value(v) -> str:
    return f'"{v}"' if isinstance(v, str) else str(int(v))


def parse_stat(text: str, top: str) -> dict:
    """The cells of module top (by its name, or a derived $paramod...\\top) from `stat`: its own
    gates and flip-flops, and the blocks it kept as hierarchy cells by their module names."""
    sections: dict = {}
    cells = None
    for line in text.splitlines():
        if "design hierarchy" in line:
            cells = None
            continue
        m = re.match(r"^=== (.*) ===\s*$", line)
        if m:
            cells = sections.setdefault(m.group(1).strip(), {})
            continue
        m = re.match(r"^\s+(\S+)\s+(\d+)\s*$", line)
        if m and cells is not None:
            cells[m.group(1)] = int(m.group(2))
    for name, cells in sections.items():
        if name == top or name.endswith("\\" + top) or re.search(r"\\" + re.escape(top) + r"(\\|$)", name):
            return cells
    raise SynthError(f"yosys's stat names no module {top} (modules: {', '.join(sections)})")


def ge_of(cells: dict) -> float:
    return sum(GATE_GE.get(k, 0.0) * n for k, n in cells.items())


def synthesize(cfg: UnitConfig, cache: Path | None = None, fast: bool = False) -> dict:
    """Yosys on one configuration, from the cache when it was done before: {cells, ge, gates,
    flops, depth, seconds, label}."""
    import fcntl

    cache = Path(cache or CACHE)
    fast = fast or cfg.abc_fast
    path = cache / f"{cfg.module}-{cfg.key()}{'-fast' if fast else ''}.json"
    cached = _read_cached(path)
    if cached is not None:
        return cached
    y = yosys_path()
    cache.mkdir(parents=True, exist_ok=True)
    # one synthesis per configuration even when sweep workers ask for it at once: the others
    # wait on its lock and read its result
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        cached = _read_cached(path)
        if cached is not None:
            return cached
        return _run_yosys(cfg, y, cache, path, fast)


def cached(cfg: UnitConfig, cache: Path | None = None) -> dict | None:
    """The configuration's result if it was synthesized before, else None."""
    return _read_cached(Path(cache or CACHE) / f"{cfg.module}-{cfg.key()}{'-fast' if cfg.abc_fast else ''}.json")


def _read_cached(path: Path) -> dict | None:
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        return None  # a torn write by an older run: synthesize again


def _run_yosys(cfg: UnitConfig, y: str, cache: Path, path: Path, fast: bool) -> dict:
    with tempfile.TemporaryDirectory(prefix=f"synth-{cfg.module}-", dir=cache) as tmp:
        t = Path(tmp)
        for name, values in cfg.tables:
            rtl.write_table(t / name, list(values))
        srcs = " ".join(str(rtl.VERILOG / s) for s in cfg.sources)
        chp = " ".join(f"-set {k} {_param_value(v)}" for k, v in cfg.params)
        # a kept block is another unit's: a black box here, so that its logic is not synthesized twice
        keep = "\n".join(f"blackbox *\\{m}" for m in cfg.keep)
        script = SCRIPT.format(sources=srcs, top=cfg.module, chparams=chp, keep=keep)
        if fast:
            script = script.replace("abc -g cmos2", "abc -fast -g cmos2")
        (t / "synth.ys").write_text(script)
        t0 = time.perf_counter()
        r = subprocess.run([y, "-q", "-l", "yosys.log", "-s", "synth.ys"], cwd=t, capture_output=True, text=True)
        secs = time.perf_counter() - t0
        if r.returncode != 0:
            log = cache / f"{cfg.module}-{cfg.key()}.log"
            if (t / "yosys.log").exists():
                shutil.copy(t / "yosys.log", log)
            tail = (r.stderr or r.stdout).strip().splitlines()[-3:]
            raise SynthError(f"yosys failed on {cfg.label()}: {' / '.join(tail)} (log: {log})")
        cells = parse_stat((t / "stat.txt").read_text(), cfg.module)
        m = re.search(r"longest topological path .*?length=(\d+)", (t / "ltp.txt").read_text(), re.I)
        depth = int(m.group(1)) if m else 0
    kept = {k.rsplit("\\", 1)[-1]: n for k, n in cells.items() if k not in GATE_GE and not k.startswith("$_")}
    res = {"label": cfg.label(), "module": cfg.module, "params": dict(cfg.params),
           "cells": {k: n for k, n in cells.items() if k.startswith("$_")}, "kept_blocks": kept,
           "ge": round(ge_of(cells), 1), "gates": sum(n for k, n in cells.items() if k in GATE_GE and k != "$_DFF_P_"),
           "flops": cells.get("$_DFF_P_", 0), "depth": depth, "seconds": round(secs, 2), "abc_fast": fast}
    tmpf = path.with_suffix(".json.tmp")
    tmpf.write_text(json.dumps(res, indent=1) + "\n")
    os.replace(tmpf, path)
    return res


def synth_units(units: list[UnitHw], workers: int | None = None, cache: Path | None = None, progress=None,
                fast: bool = False) -> dict:
    """Synthesized area of each unit: {unit: {ge, depth, parts: [...], missing}}; every distinct
    configuration once, workers at a time."""
    cfgs = []
    for u in units:
        for cfg, _, _ in u.parts:
            if cfg not in cfgs:
                cfgs.append(cfg)
    results = {}

    def one(cfg):
        if progress:
            progress(f"synthesizing {cfg.label()}")
        return cfg, synthesize(cfg, cache, fast)

    with ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1) as ex:
        for cfg, r in ex.map(one, cfgs):
            results[cfg] = r
    out = {}
    for u in units:
        parts = [{"module": cfg.module, "label": cfg.label(), "count": n, "per": role, "ge_each": results[cfg]["ge"],
                  "depth": results[cfg]["depth"], "flops_each": results[cfg]["flops"]} for cfg, n, role in u.parts]
        out[u.unit] = {"ge": round(sum(p["ge_each"] * p["count"] for p in parts), 1),
                       "depth": max((p["depth"] for p in parts), default=0), "parts": parts, "missing": u.missing}
    return out


# ---------------------------------------------------------------------------------------------
# the model's estimate of the same chip

SYNTH_UNITS = ("recip", "span_dda", "normalise", "shader", "power", "depth", "output")


CHIP_FIELDS = 12  # csrc/spanfx.h SPANFX_CHIP_FIELDS


def chip_ints(c: Chip) -> list[int]:
    return [c.coord_bits, int(c.interpolated), int(c.phong), int(c.specular), c.interp_lights, c.n_lights,
            c.max_shininess, int(c.depth), -1, c.color_channels, int(c.color_channels == 1), int(c.persp)]


def estimate(d: dict, c: Chip) -> dict:
    """The area model (rtl_model/area.c) of chip c at design d: GE by unit, and the omitted units."""
    import ctypes

    import numpy as np

    from . import design as design_mod
    from . import native

    names = native.unit_names()
    by = np.zeros(len(names))
    omitted = (ctypes.c_char_p * len(names))()
    ints = (ctypes.c_int * CHIP_FIELDS)(*chip_ints(c))
    native.lib().spanfx_area_of_chip(design_mod.to_struct(d), ints, native.ptr(by), omitted)
    return {u: round(float(by[k]), 1) for k, u in enumerate(names) if u != "input"}


def default_chip(d: dict, **kw) -> Chip:
    """A Phong chip with every datapath: one directional light, a specular material of shininess
    32, depth, three colour channels; keywords change any of it."""
    from . import design as design_mod
    from . import native

    coord = native.lib().spanfx_coord_int_bits(design_mod.to_struct(d))
    base = dict(coord_bits=coord, interpolated=True, phong=True, specular=True, interp_lights=0, n_lights=1,
                max_shininess=32, depth=True, color_channels=3)
    base.update(kw)
    return Chip(**base)


# ---------------------------------------------------------------------------------------------
# calibration: the area model against Yosys over design points spanning every method and a
# range of widths (docs/rtl.md has the table; tests/test_area_calibration.py holds the model to it)

CALIBRATION = [
    ("default", {}, {}),
    ("gouraud_rgb", {}, {"phong": False, "specular": False}),
    ("gouraud_grey_narrow", {"width": 640, "height": 480, "subpixel_bits": 2, "dda_int_bits": 4, "dda_frac_bits": 12,
                             "color_frac_bits": 8, "out_bits": 10, "out_round": "trunc", "recip_method": "nr",
                             "recip_frac_bits": 12, "recip_seed_bits": 4, "recip_iterations": 1},
     {"phong": False, "specular": False, "depth": False, "color_channels": 1}),
    ("exact_exact", {"norm_method": "exact", "power_method": "exact", "unit_frac_bits": 10},
     {"max_shininess": 16}),
    ("none_squaring", {"norm_method": "none", "power_method": "squaring"}, {"n_lights": 2, "max_shininess": 32}),
    ("taylor1_schlick", {"norm_method": "taylor1", "power_method": "schlick", "depth_func": "greater"},
     {"interp_lights": 1}),
    ("taylor2_lut", {"norm_method": "taylor2", "power_method": "lut", "power_lut_bits": 6, "power_frac_bits": 10,
                     "shade_frac_bits": 14}, {}),
    ("lut_k8_phong3", {"norm_method": "lut", "norm_lut_bits": 8, "norm_frac_bits": 14, "norm_sq_frac_bits": 14,
                       "power_lut_bits": 7, "shade_model": "phong"}, {"n_lights": 3}),
    ("lut_lerp_narrow", {"norm_method": "lut_lerp", "norm_lut_bits": 5, "norm_frac_bits": 12, "norm_sq_frac_bits": 12,
                         "normal_dda_frac_bits": 14, "unit_frac_bits": 8, "power_frac_bits": 8, "power_lut_bits": 6,
                         "color_frac_bits": 8, "shade_frac_bits": 10}, {"depth": False}),
    ("lut_nr_wide", {"norm_nr_iterations": 2, "norm_lut_bits": 7, "norm_frac_bits": 20, "norm_sq_frac_bits": 20,
                     "normal_dda_frac_bits": 24, "unit_frac_bits": 14, "power_frac_bits": 14}, {"n_lights": 4}),
    ("grey_lanes2", {"pixels_per_clock": 2}, {"color_channels": 1}),
    ("gouraud_lanes4_nr", {"pixels_per_clock": 4, "recip_method": "nr", "recip_frac_bits": 20, "recip_iterations": 3},
     {"phong": False, "specular": False}),
    ("gouraud_exact_rf12", {"recip_frac_bits": 12, "dda_frac_bits": 16, "depth_func": "gequal", "depth_bits": 16,
                            "out_bits": 12}, {"phong": False, "specular": False}),
    ("interp2_nr0", {"norm_nr_iterations": 0, "power_method": "squaring"},
     {"n_lights": 2, "interp_lights": 2, "max_shininess": 8}),
]


def calibration_points() -> list[tuple[str, dict, Chip]]:
    from . import design as design_mod

    out = []
    for name, over, chip in CALIBRATION:
        d = design_mod.resolve(design_mod.default(), over, where=f"calibration point {name}")
        if not chip.get("phong", True):
            chip = {**chip, "interp_lights": 0}
        out.append((name, d, default_chip(d, **chip)))
    return out


CALIBRATION_FILE = ROOT / "rtl_model" / "area_calibration.json"


def calibrate(out: Path = CALIBRATION_FILE, workers: int | None = None, progress=None) -> dict:
    """Synthesizes every calibration point's units (each distinct configuration once) and writes
    what Yosys gave, per point and unit, to out: the figures the area model is held to."""
    import dataclasses

    points = []
    for name, d, c in calibration_points():
        over = next(o for n, o, _ in CALIBRATION if n == name)
        points.append({"name": name, "design": over, "chip": dataclasses.asdict(c),
                       "units": synth_units(chip_units(d, c), workers, progress=progress)})
    res = {"flow": SCRIPT, "gate_ge": GATE_GE, "yosys": yosys_version(), "points": points}
    tmp = Path(out).with_suffix(".json.tmp")
    tmp.write_text(json.dumps(res, indent=1) + "\n")
    os.replace(tmp, out)
    return res


def yosys_version() -> str:
    return subprocess.run([yosys_path(), "-V"], capture_output=True, text=True).stdout.strip()


# ---------------------------------------------------------------------------------------------
# `spanfx area`

def chip_of_scene(scene, overrides: dict | None = None, width=None, height=None) -> tuple[dict, Chip]:
    """The design and the chip a scene needs at it, without rendering: the scene's engine
    stream, and presence.h on it."""
    from . import design as design_mod
    from .geometry import guard_band, screen_primitives
    from .render import resolve_design
    from .scene import Scene, load_scene
    from .stream import quantise

    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    d = resolve_design(scene, overrides, width, height)
    ds = design_mod.to_struct(d)
    prims = screen_primitives(scene, d["width"], d["height"], guard_band(d), d["interp"])
    stream = quantise(d, prims, ds)
    return d, Chip.of(ds, stream)


def chip_area(d: dict, c: Chip, source: str = "model", workers: int | None = None, progress=None) -> dict:
    """Area of chip c by unit, from the model (source "model") or synthesized (source "synth": the
    units with RTL from Yosys, setup and the edge walker, which have none, from the model):
    {area_ge, area_by_unit, area_source_by_unit}."""
    est = estimate(d, c)
    if source == "model":
        return {"area_ge": round(sum(est.values()), 1), "area_by_unit": est,
                "area_source_by_unit": {u: "model" for u in est}}
    if source != "synth":
        raise ValueError(f"area_source = {source!r}; expected model or synth")
    syn = synth_units(chip_units(d, c), workers, progress=progress)
    by, src = {}, {}
    for u, v in est.items():
        s = syn.get(u)
        if s is not None and not s["missing"]:
            by[u], src[u] = s["ge"], "synth"
        else:
            by[u], src[u] = (v, "model") if s is None or v == 0 else (v, "model (no RTL)")
    return {"area_ge": round(sum(by.values()), 1), "area_by_unit": by, "area_source_by_unit": src}


def describe(c: Chip) -> str:
    if not c.interpolated and not c.phong:
        kind = "flat"
    elif not c.phong:
        kind = "Gouraud"
    else:
        kind = (f"Phong, {c.n_lights} light{'s' if c.n_lights != 1 else ''}"
                + (f" ({c.interp_lights} interpolated)" if c.interp_lights else "")
                + (f", specular up to shininess {c.max_shininess}" if c.specular else ", no specular"))
    return (f"{kind}, {c.color_channels} colour channel{'s' if c.color_channels != 1 else ''}, "
            f"{'depth unit' if c.depth else 'no depth unit'}, "
            f"{'perspective divider, ' if c.persp else ''}sQ{c.coord_bits} positions")


def report(d: dict, c: Chip, with_synth: bool, workers: int | None = None, progress=None) -> tuple[list, dict]:
    """Rows of `spanfx area`: unit, the model's GE, Yosys's GE and logic depth (with_synth), the
    ratio, and what the unit is built of in RTL."""
    est = estimate(d, c)
    syn = synth_units(chip_units(d, c), workers, progress=progress) if with_synth else {}
    rows = []
    for u, v in est.items():
        s = syn.get(u)
        if u in ("setup", "edge_walk"):
            rtl_note = "no RTL (estimate only)"
        elif u == "persp" and v > 0:
            rtl_note = ("RTL for the exact method (spanfx_persp.v), not synthesized: estimate only"
                        if d["persp_method"] != "recip" else "no RTL for recip (estimate only)")
        elif s is None:
            rtl_note = "not on this chip" if v == 0 else ""
        elif s["missing"]:
            rtl_note = s["missing"]
        else:
            rtl_note = ", ".join(f"{p['count']} x {p['module']}" for p in s["parts"])
        ge = s["ge"] if s is not None and not s["missing"] else None
        rows.append({"unit": u, "model_ge": v, "synth_ge": ge, "depth": s["depth"] if ge is not None else None,
                     "rtl": rtl_note})
    return rows, syn


PART_KINDS = ("adder", "comparator", "register", "mux", "multiplier", "divider", "rom", "ram", "shifter",
              "array_divider", "range_check", "incrementer")
SCALE_FILE = ROOT / "rtl_model" / "area_scale.inc"


def model_parts(d: dict, c: Chip) -> list[dict]:
    """The area model's parts of chip c (area.h): unit, kind, count, widths, role, and the GE of
    its components before its unit's calibration."""
    import ctypes

    from . import design as design_mod
    from . import native

    names = native.unit_names()
    out = (ctypes.c_int * (5 * 96))()
    what = (ctypes.c_char_p * 96)()
    ints = (ctypes.c_int * CHIP_FIELDS)(*chip_ints(c))
    lib = native.lib()
    n = lib.spanfx_area_parts_of_chip(design_mod.to_struct(d), ints, out, what)
    return [{"unit": names[out[5 * k]], "kind": PART_KINDS[out[5 * k + 1]], "count": out[5 * k + 2],
             "a": out[5 * k + 3], "b": out[5 * k + 4], "what": what[k].decode(),
             "component_ge": lib.spanfx_component_ge_of(*(out[5 * k + j] for j in range(1, 5))),
             "array": bool(lib.spanfx_part_is_array(out[5 * k + 1]))} for k in range(n)]


def fit_rows(data: dict | None = None):
    """The calibration as a fitting problem: per (point, unit) the model's uncalibrated GE of its
    arrays and of the rest (its features), Yosys's GE, and the tag."""
    import numpy as np

    data = data or json.loads(CALIBRATION_FILE.read_text())
    rows, ys, tags = [], [], []
    for pt in data["points"]:
        d = _point_design(pt)
        parts = model_parts(d, Chip(**pt["chip"]))
        for u, s in pt["units"].items():
            if s["missing"] or s["ge"] <= 0:
                continue
            mine = [p for p in parts if p["unit"] == u]
            rows.append([sum(p["component_ge"] for p in mine if p["array"]),
                         sum(p["component_ge"] for p in mine if not p["array"])])
            ys.append(s["ge"])
            tags.append((pt["name"], u))
    return np.array(rows), np.array(ys), tags


def _nnls(A, y, iters: int = 5000):
    """Non-negative least squares by projected gradient (the problems here are small)."""
    import numpy as np

    x = np.maximum(np.linalg.lstsq(A, y, rcond=None)[0], 0)
    L = np.linalg.norm(A, 2) ** 2
    for _ in range(iters):
        x = np.maximum(x - A.T @ (A @ x - y) / L, 0)
    return x


def _minimax_nnls(A, y, rounds: int):
    """Non-negative x minimising the largest relative error of A x against y, by least squares
    with the largest errors weighted up round by round (Lawson's iteration)."""
    import numpy as np

    used = A.any(axis=0)
    w = np.ones(len(y))
    x = np.zeros(A.shape[1])
    best = None
    for _ in range(max(1, rounds)):
        W = w / y
        x[used] = _nnls(A[:, used] * W[:, None], y * W)
        rel = np.abs(A @ x - y) / y
        if best is None or rel.max() < best[0]:
            best = (rel.max(), x.copy(), rel.copy())
        w = w * (1 + rel / max(rel.max(), 1e-12))
        w /= w.mean()
    return best[1], best[2], used


def fit_constants(data: dict | None = None, rounds: int = 80) -> dict:
    """Each unit's calibration factors {arrays, rest} (area.h) that bring the area model closest
    to Yosys over the calibration points: the largest relative error over the points minimised.
    A unit whose parts have no arrays gets its rest factor for both."""
    import numpy as np

    A, y, tags = fit_rows(data)
    out, worst = {}, []
    for u in SYNTH_UNITS:
        m = np.array([t[1] == u for t in tags])
        if not m.any():
            continue
        x, rel, used = _minimax_nnls(A[m], y[m], rounds)
        f = [round(float(v), 4) for v in x]
        if not used[0]:
            f[0] = f[1]
        out[u] = f
        worst += [(round(float(r), 4), t) for r, t in zip(rel, [t for t, mm in zip(tags, m) if mm])]
    return {"scale": out, "worst": sorted(worst, reverse=True)[:12]}


def write_scale(scale: dict, out: Path = SCALE_FILE) -> None:
    """area_scale.inc: the factors as area.c's table, a row per spanfx_unit (0: no RTL, no
    calibration)."""
    from . import native

    rows = [f"    {{{scale[u][0]:.4f}, {scale[u][1]:.4f}}}, /* {u} */" if u in scale else
            f"    {{0.0, 0.0}}, /* {u}: no RTL */" for u in native.unit_names()]
    text = ("/* area_scale.inc: each unit's area calibration {arrays, rest} (area.h), written by\n"
            " * `python -m pyharness.synth fit --write` from rtl_model/area_calibration.json. */\n"
            + "\n".join(rows) + "\n")
    tmp = Path(out).with_suffix(".inc.tmp")
    tmp.write_text(text)
    os.replace(tmp, out)


def _point_design(pt: dict) -> dict:
    from . import design as design_mod

    return design_mod.resolve(design_mod.default(), pt["design"], where=f"calibration point {pt['name']}")


AREA_SOURCES = ("model", "synth")


def frame_area(d: dict, stream, source: str = "model", progress=None, workers: int | None = None) -> dict:
    """area_figures' area keys for a design and a stream, from the area model or synthesized
    (chip_area), with area_source and, synthesized, the source of each unit."""
    from . import design as design_mod

    if source not in AREA_SOURCES:
        raise ValueError(f"area_source = {source!r}; expected one of {', '.join(AREA_SOURCES)}")
    r = chip_area(d, Chip.of(design_mod.to_struct(d), stream), source, workers, progress=progress)
    return {"area_ge": r["area_ge"], "area_by_unit": r["area_by_unit"], "area_source": source,
            **({"area_source_by_unit": r["area_source_by_unit"]} if source == "synth" else {})}


def calibration_table(data: dict | None = None) -> tuple[str, float, float]:
    """The calibration as a Markdown table: per point and unit Yosys's GE and the model's error
    against it, per point the totals; and the largest errors per unit and in total."""
    data = data or json.loads(CALIBRATION_FILE.read_text())
    head = "| point | " + " | ".join(SYNTH_UNITS) + " | total |"
    lines = [head, "|---" * (len(SYNTH_UNITS) + 2) + "|"]
    worst_u = worst_t = 0.0
    for pt in data["points"]:
        est = estimate(_point_design(pt), Chip(**pt["chip"]))
        cells, tm, ts = [], 0.0, 0.0
        for u in SYNTH_UNITS:
            s = pt["units"].get(u)
            if s is None or s["missing"]:
                cells.append("-")
                continue
            e = est[u] / s["ge"] - 1
            worst_u = max(worst_u, abs(e))
            tm, ts = tm + est[u], ts + s["ge"]
            cells.append(f"{s['ge']:,.0f} ({100 * e:+.0f} %)")
        et = tm / ts - 1
        worst_t = max(worst_t, abs(et))
        lines.append(f"| {pt['name']} | " + " | ".join(cells) + f" | {ts:,.0f} ({100 * et:+.1f} %) |")
    return "\n".join(lines), worst_u, worst_t


def main(argv=None) -> int:
    import argparse
    import sys

    ap = argparse.ArgumentParser(prog="python -m pyharness.synth", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("calibrate", help="synthesize every calibration point (cached) and write "
                                         "rtl_model/area_calibration.json")
    c.add_argument("--workers", type=int)
    sub.add_parser("table", help="the calibration table: Yosys's GE per point and unit, the model's error")
    f = sub.add_parser("fit", help="each unit's calibration factors (arrays, rest) that fit the calibration best")
    f.add_argument("--write", action="store_true", help="write them to rtl_model/area_scale.inc (then rebuild)")
    a = ap.parse_args(argv)
    try:
        if a.cmd == "calibrate":
            calibrate(workers=a.workers, progress=lambda m: print(f"  .. {m}", file=sys.stderr, flush=True))
        if a.cmd == "fit":
            r = fit_constants()
            for u, (fa, fr) in r["scale"].items():
                print(f"{u:10s} arrays {fa:.4f}  rest {fr:.4f}")
            print("largest errors:", ", ".join(f"{p} {u} {100 * e:.1f} %" for e, (p, u) in r["worst"][:5]))
            if a.write:
                write_scale(r["scale"])
                print(f"wrote {SCALE_FILE.relative_to(ROOT)}")
            return 0
        text, wu, wt = calibration_table()
        print(text)
        print(f"\nlargest error of the model against Yosys: {100 * wu:.1f} % per unit, {100 * wt:.1f} % in total")
        return 0
    except (SynthError, OSError, ValueError) as e:
        print(f"spanfx synth: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    import sys

    sys.exit(main())
