"""The stability catalogue: stiff and extreme cases, each with its expected behaviour written
down, run against one or more design points (`spanfx stability`).

The bound of a case is the design's own: its per-pixel a-priori bound (pyharness/bounds.py,
composed from the unit contracts), whatever the design; `bound_lsb` is its largest value over
the pixels checked. Each case also writes down what it demands (`demand_lsb`, the error a sound
design keeps there), and the events it expects.
Verdicts:
  within bound  every pixel within the design's bound at that pixel;
  flagged       pixels above their bound, each on a primitive with an event that explains it
                (an input outside its format, a saturated gradient or start value, a wrapped
                adder); events that clamp toward the true value (the normaliser's and the
                shader's registers, the output) explain nothing and are only reported;
  fails         a pixel above its bound that no event of its primitive explains (a silent
                error, or an event whose error exceeds what it explains), coverage with holes or
                double hits or unlike the reference's, an expected event or error that did not
                come, or the case raised something else. The row says why.
A verdict within bound with an error above the case's demand is noted: the design states that
error (its bound says so), the case shows it.
A case never stops the catalogue: a failing case records its message and the next one runs.
"""

from __future__ import annotations

import json
import math
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from . import bounds as bounds_mod
from . import design as design_mod
from . import metrics, native
from .geometry import ScreenPrims
from .mesh import MeshError, load_obj
from .render import Frame, run_both
from .stream import atomic_write, quantise

AMBIENT = np.array([[0.1, 0.1, 0.12]])


def prims(W: int, H: int, xy: np.ndarray, shading: int, color=None, normal=None, flat=None, lights=None,
          shininess: float = 32.0, specular: float = 0.5) -> ScreenPrims:
    """Screen primitives from triangle corners xy (P, 3, 2) in pixels, with per-vertex colours
    (P, 3, 3) or normals (P, 3, 3), one material and directional lights [(L, intensity)]."""
    xy = np.asarray(xy, float).reshape(-1, 3, 2)
    P = xy.shape[0]
    V = 3 * P
    color = np.full((V, 3), 0.5) if color is None else np.asarray(color, float).reshape(V, 3)
    normal = np.tile([0.0, 0.0, 1.0], (V, 1)) if normal is None else np.asarray(normal, float).reshape(V, 3)
    flat = np.full((P, 3), 0.5) if flat is None else np.asarray(flat, float).reshape(P, 3)
    lights = lights or [((0.0, 0.0, 1.0), 1.0)]
    L = np.array([np.asarray(l, float) / np.linalg.norm(l) for l, _ in lights])
    Hv = L + np.array([0.0, 0.0, 1.0])
    Hv /= np.linalg.norm(Hv, axis=1)[:, None]
    inten = np.array([i for _, i in lights])
    return ScreenPrims(W, H, np.arange(0, V + 1, 3, dtype=np.int64), np.full(P, shading, np.uint8),
                       xy[:, :, 0].ravel(), xy[:, :, 1].ravel(), np.zeros(V), color, flat, normal,
                       prim_material=np.zeros(P, np.int32), mat_ambient=AMBIENT,
                       mat_diffuse=(0.7 * inten)[None, :, None] * np.ones((1, len(lights), 3)),
                       mat_specular=(specular * inten)[None, :, None] * np.ones((1, len(lights), 3)),
                       mat_shininess=np.array([shininess]), light_dir=L, light_half=Hv)


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@dataclass
class Case:
    name: str
    expected: str                   # the behaviour the case demands, written down
    demand_lsb: float               # the error a sound design keeps on this case
    build: Callable[[dict], ScreenPrims]
    size: tuple[int, int] = (64, 64)
    expect_events: tuple[str, ...] = ()   # counters that may (and, if listed as required, must) fire
    require_events: bool = False
    tiling: bool = False            # every pixel centre inside `tiling_region` drawn exactly once
    tiling_region: Callable[[int, int], np.ndarray] | None = None
    expect_error: str | None = None  # the case must be refused with this in the message
    draws: bool = True              # the case covers pixels: one that draws nothing measures nothing
    design: dict | None = None      # fields the case needs set, over the design's (held to its widths)


# ---------------------------------------------------------------------------------------------
# the cases

def _opposite(d):
    # the normal's z goes +1 -> -1 -> +1 across the triangle, zero on the centres of column 31
    n = [[0, 0, 1], [0, 0, -1], [0, 0, 1]]
    return prims(64, 64, [[[3.5, 4], [59.5, 32], [3.5, 60]]], 2, normal=n)


def _near_opposite(d):
    h = math.radians(179.0) / 2
    n = [[-math.sin(h), 0, math.cos(h)], [math.sin(h), 0, math.cos(h)], [-math.sin(h), 0, math.cos(h)]]
    return prims(64, 64, [[[2, 2], [62, 32], [2, 62]]], 2, normal=n)


def _sliver(d):
    # 4000 pixels long, 0.4 pixel wide: aspect 1:10^4, across the centres of rows 10 and 30
    xy = [[[20, 10.3], [4020, 10.5], [20, 10.7]], [[20, 30.3], [4020, 30.7], [4020, 30.3]]]
    col = [[0.1, 0.2, 0.3], [0.9, 0.8, 0.7], [0.5, 0.1, 0.9]] * 2
    return prims(4096, 40, xy, 1, color=col)


def _zero_area(d):
    xy = [[[10, 10], [10, 10], [10, 10]], [[5, 5], [20, 20], [35, 35]], [[5, 40], [30, 40], [60, 40]]]
    return prims(64, 64, xy, 1)


def _subpixel(d):
    rng = np.random.default_rng(3)
    c = rng.uniform(2, 62, (600, 1, 2))
    xy = c + rng.uniform(-0.6, 0.6, (600, 3, 2))
    col = rng.uniform(0, 1, (600, 3, 3))
    return prims(64, 64, xy, 1, color=col)


def _full_screen(d):
    W, H = 8192, 64
    xy = [[[0, 0], [W, 0], [0, H]], [[W, 0], [W, H], [0, H]]]
    col = [[0.02, 0.5, 0.98], [0.98, 0.3, 0.02], [0.3, 0.98, 0.5], [0.98, 0.3, 0.02], [0.5, 0.5, 0.5],
           [0.3, 0.98, 0.5]]
    return prims(W, H, xy, 1, color=col)


def _at_limits(d):
    lim = 2.0 ** design_mod.coord_int_bits(d) - 2.0 ** -d["subpixel_bits"]
    # every vertex at the format's edge, the screen inside (x + y >= 0)
    xy = [[[lim, lim], [-lim, lim], [lim, -lim]]]
    return prims(64, 64, xy, 1, color=[[0.2, 0.4, 0.6], [0.6, 0.4, 0.2], [0.4, 0.6, 0.2]])


def _beyond_limits(d):
    lim = 2.0 ** design_mod.coord_int_bits(d)
    return prims(64, 64, [[[-lim - 3, 0], [30, 0], [0, 30]]], 1)


def _exponents(d):
    xy, n = [], []
    for k in range(4):
        x0 = 16 * k
        xy += [[[x0 + 1, 2], [x0 + 15, 2], [x0 + 1, 62]], [[x0 + 15, 2], [x0 + 15, 62], [x0 + 1, 62]]]
        n += [[-0.3, -0.3, 1], [0.3, -0.3, 1], [-0.3, 0.3, 1], [0.3, -0.3, 1], [0.3, 0.3, 1], [-0.3, 0.3, 1]]
    return prims(64, 64, xy, 2, normal=_unit(n))


def _exponents_case(n):
    def build(d):
        p = _exponents(d)
        p.mat_shininess = np.array([float(n)])
        return p
    return build


def _grazing(d):
    L = (math.sin(math.radians(89.9)), 0.0, math.cos(math.radians(89.9)))
    n = _unit([[0, 0, 1], [0.02, 0, 1], [0, 0.02, 1]])
    return prims(64, 64, [[[2, 2], [62, 2], [2, 62]]], 2, normal=n, lights=[(L, 1.0)])


def _persp(ratio: float):
    """A Gouraud triangle whose vertices lie 1, sqrt(ratio) and ratio times as deep (1/w apart by
    that much), as a floor reaching from the near plane to the horizon does."""
    def build(d):
        xy = [[[2, 4], [62, 30], [6, 62]]]
        col = [[0.1, 0.9, 0.2], [0.9, 0.1, 0.5], [0.4, 0.4, 0.95]]
        p = prims(64, 64, xy, 1, color=col)
        p.invw = np.array([1.0, 1.0 / ratio, 1.0 / math.sqrt(ratio)])
        return p
    return build


def _light_sum(d):
    lights = [((0, 0, 1), 1.0), ((0.3, 0, 1), 1.0), ((0, 0.3, 1), 1.0)]
    col = [[1.4, 1.2, 0.9], [1.8, 1.5, 1.2], [0.6, 1.1, 1.9]]
    p = prims(64, 64, [[[2, 2], [62, 2], [2, 62]], [[62, 2], [62, 62], [2, 62]]], 2,
              normal=_unit([[0, 0, 1], [0.1, 0, 1], [0, 0.1, 1]] * 2), lights=lights)
    p.prim_shading[1] = 1
    p.color[3:6] = col
    return p


def _tiling(d):
    # a 12 x 9 grid of quads with jittered inner vertices, split along alternating diagonals:
    # every pixel centre inside the outer rectangle must be drawn exactly once
    rng = np.random.default_rng(5)
    nx, ny, W, H = 12, 9, 96, 72
    gx, gy = np.meshgrid(np.linspace(4, W - 4, nx + 1), np.linspace(4, H - 4, ny + 1))
    inner = (slice(1, -1), slice(1, -1))
    gx[inner] += rng.uniform(-2.5, 2.5, gx[inner].shape)
    gy[inner] += rng.uniform(-2.5, 2.5, gy[inner].shape)
    # snap some vertices onto pixel centres and corners, where ties are decided
    gx[::3, ::2] = np.round(gx[::3, ::2]) + 0.5
    gy[::2, ::3] = np.round(gy[::2, ::3])
    xy = []
    for j in range(ny):
        for i in range(nx):
            a, b = (gx[j, i], gy[j, i]), (gx[j, i + 1], gy[j, i + 1])
            c, e = (gx[j + 1, i + 1], gy[j + 1, i + 1]), (gx[j + 1, i], gy[j + 1, i])
            xy += [[a, b, c], [a, c, e]] if (i + j) % 2 else [[a, b, e], [b, c, e]]
    col = rng.uniform(0, 1, (len(xy), 3, 3))
    return prims(W, H, xy, 1, color=col)


def _tiling_region(W, H):
    ys, xs = np.mgrid[0:H, 0:W] + 0.5
    return (xs > 4) & (xs < W - 4) & (ys > 4) & (ys < H - 4)


def _mesh_normals(d, tmp: Path) -> str:
    """A mesh file whose normals include a zero-length one (replaced by the vertex's area-weighted
    normal, counted) and, in a second file, a NaN one (refused with the file and line)."""
    from .geometry import screen_primitives
    from .scene import load_scene

    (tmp / "zero_normal.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nvn 0 0 0\nvn 0 0 1\nvn 0 0 1\n"
                                         "f 1//1 2//2 3//3\n")
    (tmp / "zero.toml").write_text('[image]\nwidth = 32\nheight = 32\n[camera]\nposition = [0, 0, 4]\n'
                                   'target = [0, 0, 0]\n[[lights]]\ndirection = [0, 0, -1]\n[[objects]]\n'
                                   'mesh = "zero_normal.obj"\nnormals = "file"\nshading = "phong"\n')
    p = screen_primitives(load_scene(tmp / "zero.toml"))
    replaced = p.stats.get("normals_replaced", 0)
    if replaced != 1 or not np.all(np.isfinite(p.normal)) or not np.allclose(np.linalg.norm(p.normal, axis=1), 1):
        raise AssertionError(f"the zero-length normal was not replaced (replaced {replaced})")
    (tmp / "bad_normals.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nvn nan 0 1\nvn 0 0 1\n"
                                         "f 1//1 2//2 3//3\n")
    load_obj(tmp / "bad_normals.obj")
    return "the NaN normal was accepted"


CASES: list[Case] = [
    Case("opposite_normals", "vertex normals +z and -z: the interpolated normal crosses zero on column 31; "
         "there the normaliser outputs the zero vector (ambient only) and counts it; elsewhere within the "
         "normaliser's bound (the pixels beside the crossing are where the design's bound has no finite value)",
         4.0, _opposite, expect_events=("norm_degenerate", "sat.shader"), require_events=True),
    Case("near_opposite_179", "normals 179 degrees apart: |N| drops to 0.0087 mid-span; N.N keeps few bits "
         "there, so table normalisers overshoot (normtable: up to 15 LSB of diffuse)", 16.0, _near_opposite),
    Case("sliver_1e4", "a 4000 x 0.4 pixel sliver (aspect 1:10^4): exact coverage; its steep cross-gradient "
         "saturates narrow registers (counted); within 1 LSB with the default 6 integer bits", 1.0, _sliver,
         size=(4096, 40), expect_events=("sat.setup",)),
    Case("zero_area_collinear", "a point and two collinear triangles: rejected by setup (counted), nothing drawn, "
         "as in the reference", 0.0, _zero_area, expect_events=("prims_degenerate",), require_events=True,
         draws=False),
    Case("subpixel", "600 triangles smaller than a pixel: coverage identical to the reference's edge tests, "
         "colours within 1 LSB; those that snap to zero area are rejected and those with steep gradients "
         "saturate them (both counted)", 1.0, _subpixel, expect_events=("prims_degenerate", "sat.setup")),
    Case("full_screen_8192", "two triangles filling an 8192 x 64 screen (the widest supported: width <= 8192 and "
         "<= 2^(coord_int_bits-1)): 8192-pixel spans, the longest DDA runs; drift within 1 LSB when "
         "dda_frac_bits >= coord_int_bits + out_bits", 1.0, _full_screen, size=(8192, 64)),
    Case("at_coordinate_limits", "vertices one subpixel inside the coordinate format (+-2^coord_int_bits: the "
         "screen and a guard band as wide again on each side): accepted, the on-screen part drawn within 1 LSB", 1.0, _at_limits),
    Case("beyond_coordinate_limits", "a vertex outside sQ(coord_int_bits).(subpixel_bits): refused at the engine "
         "boundary with the vertex named (the geometry stage culls such primitives before: culled_outside)",
         0.0, _beyond_limits, expect_error="is outside sQ"),
    *[Case(f"exponent_{n}", f"Phong specular exponent {n}: within the power unit's stated bound for the "
           "design's method", math.inf, _exponents_case(n), expect_events=("sat.output", "sat.shader"))
      for n in (1, 32, 1024, 2048)],
    Case("grazing_light", "light 89.9 degrees from the normal (N.L ~ 0.0017): diffuse nearly zero, no spurious "
         "specular (the specular term needs N.L > 0)", 2.0, _grazing),
    Case("light_sum_above_1", "three lights summing above 1: the shader and the output quantiser saturate "
         "(counted); the clamped colours within 2 LSB", 2.0, _light_sum,
         expect_events=("sat.output", "sat.shader", "sat.input"), require_events=True),
    Case("bad_normals_in_mesh", "vertex normals from a mesh file: a zero-length one is replaced by the vertex's "
         "area-weighted normal (counted: normals_replaced); a NaN one is refused naming the file and line", 0.0, None,
         expect_error="bad_normals.obj:5"),
    Case("persp_depth_ratio_1e4", "interp = perspective, a triangle 10^4 times deeper at one vertex than at "
         "another: q spans 1 to 10^-4 (uQ1.16 keeps 6.5 codes of it), the divider amplifies the accumulators' "
         "error by up to 1/q; within the design's bound", 2.0, _persp(1e4), design={"interp": "perspective"}),
    Case("persp_depth_ratio_1e6", "the same at 10^6, beyond the 2^-16 of the 1/w codes: the far vertex's q "
         "saturates to one LSB (counted: sat.input), which moves its weight by a factor of 15; the bound takes "
         "the code's error (at most the colours' range), so it holds, wide", math.inf, _persp(1e6),
         expect_events=("sat.input",), require_events=True, design={"interp": "perspective"}),
    Case("closed_tiling", "a jittered grid of 216 triangles with shared edges and vertices, some on pixel centres "
         "and corners: every pixel centre inside drawn exactly once (no hole, no double hit)", 1.0, _tiling,
         size=(96, 72), tiling=True, tiling_region=_tiling_region),
]


# Clamping to [0, 1] at the output is the definition of the image (the reference is clamped the
# same way): reported, but not a reason to flag.
BENIGN = {"sat.output"}


def _events(counters: dict) -> dict:
    ev = {f"sat.{u}": v for u, v in counters["sat"].items() if v}
    ev.update({f"wrap.{u}": v for u, v in counters["wrap"].items() if v})
    for k in ("norm_degenerate", "prims_degenerate"):
        if counters.get(k):
            ev[k] = counters[k]
    return ev


def run_case(case: Case, overrides: dict, tmp: Path) -> dict:
    row = {"case": case.name, "expected": case.expected, "demand_lsb": case.demand_lsb}
    try:
        if case.build is None:
            try:
                msg = _mesh_normals(None, tmp)
            except MeshError as e:
                row.update(verdict="within bound" if case.expect_error in str(e) else "fails",
                           bound_lsb=None, max_abs_lsb=0, rms_lsb=0.0, events={"normals_replaced": 1},
                           note=f"zero-length normal replaced (1); NaN refused: {e}")
                return row
            row.update(verdict="fails", note=msg, bound_lsb=None)
            return row
        W, H = case.size
        d = design_mod.resolve(overrides, {"width": W, "height": H})
        if case.design:
            d = design_mod.resolve(d, case.design)
            d = design_mod.resolve(d, {"persp_frac_bits": min(d["persp_frac_bits"], d["dda_frac_bits"],
                                                              d["normal_dda_frac_bits"])})
        ds = design_mod.to_struct(d)
        try:
            stream = quantise(d, case.build(d), ds)
            r = run_both(ds, stream, W, H)
        except native.SpanfxError as e:
            if case.expect_error and case.expect_error in str(e):
                row.update(verdict="within bound", bound_lsb=None, max_abs_lsb=0, rms_lsb=0.0, events={},
                           note=f"refused: {e}")
            else:
                row.update(verdict="fails", note=f"error: {e}")
            return row
        if case.expect_error:
            row.update(verdict="fails", note=f"expected an error containing {case.expect_error!r}; none came")
            return row
        counters, ids = r.counters, r.ids
        e = metrics.shading_error(r.rgb, ids, r.ref, r.ref_ids, d["out_bits"], depth_unit=counters["busy"]["depth"] > 0)
        frame = Frame(None, d, stream, r.rgb, ids, r.ref, r.ref_ids, counters, {}, {}, None, r.prim_events,
                      r.shade_aux, r.ref_depth)
        fb = bounds_mod.frame_bounds(d, stream, ids, r.ref_ids, r.prim_events, r.shade_aux)
        chk = bounds_mod.check(frame, fb)
        b = chk["bound"]
        events = _events(counters)
        _, code = metrics.reference_codes(r.ref, d["out_bits"])
        err = np.abs(r.rgb.astype(np.float64) - code)
        over = fb.measured[:, :, None] & (err > fb.bound + 1e-9)
        explained = int((over.any(axis=2) & fb.excused).sum())
        row.update(bound_lsb=b["max_lsb"], max_abs_lsb=e["max_abs_lsb"], rms_lsb=round(e["rms_lsb"], 4),
                   coverage_mismatch_pixels=e["coverage_mismatch_pixels"], events=events,
                   pixels=int((ids >= 0).sum()), silent_pixels=chk["silent_error_pixels"],
                   explained_pixels=explained, unbounded_pixels=b["pixels_unbounded"], gate_pixels=b["gate_pixels"])
        holes = double = 0
        if case.tiling:
            region = case.tiling_region(W, H)
            holes = int((region & (ids < 0)).sum())
            # every fragment counts, written or rejected by a depth unit (a double hit is an
            # overlap, so depth_test = auto builds one)
            double = int(counters["pixels_shaded"] + counters["depth_failed"] - (ids >= 0).sum())
        row.update(holes=holes, double_hits=double)
        unexpected = [k for k in events if k not in case.expect_events and k not in BENIGN]
        shown = ", ".join(f"{k} {v}" for k, v in events.items() if k not in BENIGN)
        checked = fb.measured & ~fb.excused & np.isfinite(fb.bound).all(axis=2)
        worst = float(err.max(axis=2)[checked].max(initial=0))
        demand = "" if worst <= case.demand_lsb else (f"; {worst:g} LSB on the checked pixels, above the case's demand "
                                                      f"of {case.demand_lsb:g} (within the design's own bound)")
        if e["coverage_mismatch_pixels"] or holes or double:
            row.update(verdict="fails", note="coverage differs from the reference, or holes / double hits")
        elif case.draws != bool(row["pixels"]):
            row.update(verdict="fails", note="the case draws nothing, so it measures nothing" if case.draws
                       else f"the case should draw nothing, and drew {row['pixels']} pixels")
        elif case.require_events and not any(k in events for k in case.expect_events):
            row.update(verdict="fails", note=f"expected events {case.expect_events} were not counted")
        elif chk["silent_error_pixels"]:
            s0 = chk["silent_errors"][0]
            row.update(verdict="fails", note=f"{chk['silent_error_pixels']} pixels above the design's bound that no "
                       f"event explains (a silent error), e.g. ({s0['x']}, {s0['y']}): {s0['error_lsb']} LSB, bound "
                       f"{s0['bound_lsb']:g}" + (f"; events counted: {shown}" if shown else ""))
        elif explained:
            row.update(verdict="flagged", note=f"{explained} pixels above the bound, each on a primitive whose events "
                       f"explain it: {shown}" + (f" (not foreseen: {', '.join(unexpected)})" if unexpected else ""))
        else:
            row.update(verdict="within bound", note=(f"events counted: {shown}" if shown else "") + demand
                       + (f"; not foreseen: {', '.join(unexpected)}" if unexpected else ""))
            row["note"] = row["note"].lstrip("; ")
    except Exception as exc:  # a case must never stop the catalogue
        row.update(verdict="fails", note=f"{type(exc).__name__}: {exc}",
                   trace=traceback.format_exc(limit=3))
    return row


def run(designs: list[tuple[str, dict]], tmp: Path, progress=None) -> list[dict]:
    rows = []
    for dname, overrides in designs:
        for case in CASES:
            if progress:
                progress(f"{dname}: {case.name}")
            r = run_case(case, overrides, tmp)
            r["design"] = dname
            rows.append(r)
    return rows


def markdown(rows: list[dict]) -> str:
    out = ["# Stability catalogue", "",
           "The bound is the design's own per-pixel bound (its largest value over the pixels checked); the "
           "demand is what the case asks of a sound design.", "",
           "| case | design | verdict | max / rms error (LSB) | bound | demand | events | holes / double hits | note |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ev = ", ".join(f"{k} {v}" for k, v in r.get("events", {}).items()) or "-"
        err = f"{r.get('max_abs_lsb', '-')} / {r.get('rms_lsb', '-')}"
        hd = f"{r.get('holes', 0)} / {r.get('double_hits', 0)}"
        bound = r.get("bound_lsb")
        bound = "-" if bound is None else f"{bound:g}"
        dem = r.get("demand_lsb")
        dem = "its bound" if dem is None or math.isinf(dem) else f"{dem:g}"
        out.append(f"| {r['case']} | {r['design']} | {r['verdict']} | {err} | {bound} | {dem} | "
                   f"{ev} | {hd} | {r.get('note', '').replace('|', '/')} |")
    out += ["", "## Expected behaviour", ""]
    seen = set()
    for r in rows:
        if r["case"] not in seen:
            seen.add(r["case"])
            out.append(f"- **{r['case']}**: {r['expected']}")
    return "\n".join(out) + "\n"


FILES = ("stability.json", "stability.md")


def write(rows: list[dict], out: Path) -> None:
    """The catalogue's results as one output set (outset.py)."""
    from .outset import OutputSet

    text = json.dumps(rows, indent=1) + "\n"
    md = markdown(rows)
    with OutputSet(out, "stability", FILES) as o:
        atomic_write(o.path / "stability.json", lambda f: f.write(text.encode()))
        atomic_write(o.path / "stability.md", lambda f: f.write(md.encode()))
        o.commit()
