"""A randomized corpus of frames that enforces the no-silent-error invariant.

Each case is a random valid design point and either a random scene (procedural shapes and a
mesh with random transforms, materials, lights and camera, through the geometry stage) or a
random screen-space stream (triangles and convex polygons of any size and place, slivers,
repeated vertices, primitives reaching past the frame). A case passes when no pixel is above the
design's bound without an event of its primitive (pyharness/bounds.py) and the model covers
exactly the pixels the reference covers.

The generator takes its choices from a `Draw`: `RngDraw` (numpy, for the soak: `make soak`,
`python -m pyharness.corpus --seconds N`) or `HypothesisDraw` (tests/test_corpus.py, where
hypothesis shrinks a failure to a small case and keeps it in its database).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass

import numpy as np

from . import bounds as bounds_mod
from . import design as design_mod
from . import native
from .geometry import ScreenPrims, guard_band, screen_primitives
from .render import Frame, run_both
from .scene import Camera, Light, Material, Object, Scene
from .stream import quantise


class RngDraw:
    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)

    def integer(self, lo: int, hi: int) -> int:
        return int(self.rng.integers(lo, hi + 1))

    def real(self, lo: float, hi: float) -> float:
        return float(self.rng.uniform(lo, hi))

    def choice(self, options):
        return options[int(self.rng.integers(0, len(options)))]

    def coin(self, p: float = 0.5) -> bool:
        return bool(self.rng.random() < p)


class HypothesisDraw:
    """Choices from hypothesis's `data` object (st.data()), so that it can shrink them."""

    def __init__(self, data):
        from hypothesis import strategies as st

        self.data, self.st = data, st

    def integer(self, lo: int, hi: int) -> int:
        return self.data.draw(self.st.integers(lo, hi))

    def real(self, lo: float, hi: float) -> float:
        return self.data.draw(self.st.floats(lo, hi, allow_nan=False, allow_infinity=False))

    def choice(self, options):
        return self.data.draw(self.st.sampled_from(list(options)))

    def coin(self, p: float = 0.5) -> bool:
        return self.data.draw(self.st.booleans())


# design fields a case varies, with the values it draws from; the rest keep their defaults
DESIGN_CHOICES = {
    "subpixel_bits": [0, 1, 2, 4, 6, 8],
    "pos_round": ["trunc", "half_up", "half_even"],
    "prestep": [True, False],
    "color_frac_bits": [6, 8, 10, 12, 16],
    "color_round": ["trunc", "half_up", "half_even"],
    "recip_method": ["exact", "nr"],
    "recip_frac_bits": [10, 16, 20, 24, 28],
    "recip_seed_bits": [3, 5, 6, 8],
    "recip_iterations": [0, 1, 2, 3],
    "dda_int_bits": [3, 4, 6, 8],
    "dda_frac_bits": [12, 16, 20, 24, 28],
    "grad_round": ["trunc", "half_up", "half_even"],
    "out_bits": [8, 10, 12, 16],
    "out_round": ["trunc", "half_up"],
    "normal_frac_bits": [8, 10, 12, 14],
    "normal_dda_int_bits": [3, 4, 6],
    "normal_dda_frac_bits": [14, 16, 20, 24],
    "norm_method": ["exact", "none", "taylor1", "taylor2", "lut", "lut_lerp", "lut_nr"],
    "norm_sq_frac_bits": [12, 14, 16, 20],
    "norm_frac_bits": [10, 12, 16, 20],
    "norm_lut_bits": [4, 6, 8],
    "norm_nr_iterations": [0, 1, 2],
    "norm_round": ["trunc", "half_up", "half_even"],
    "unit_frac_bits": [8, 10, 12, 14, 16],
    "shade_model": ["blinn", "phong"],
    "power_method": ["exact", "lut", "lut_lerp", "squaring", "schlick"],
    "power_frac_bits": [10, 12, 14, 16],
    "power_lut_bits": [4, 6, 8],
    "shade_frac_bits": [10, 12, 16, 20],
    "shade_round": ["trunc", "half_up", "half_even"],
    "depth_test": ["off", "on", "auto"],
    "depth_bits": ["auto", 12, 16],
    "depth_func": ["less", "lequal", "greater", "gequal", "always"],
    "interp": ["affine", "perspective"],
    "persp_method": ["exact", "recip", "subdivide"],
    "persp_frac_bits": [8, 12, 16, 20],
    "persp_span": [2, 4, 16, 64],
    "persp_recip_frac_bits": [10, 16, 20, 24],
    "persp_recip_seed_bits": [3, 6, 8],
    "persp_recip_iterations": [0, 1, 2],
}


def draw_design(draw, width: int, height: int) -> dict:
    """A valid design point: some fields drawn, the rest default, combinations repaired."""
    d = {"width": width, "height": height}
    for name in DESIGN_CHOICES:
        if draw.coin(0.35):
            d[name] = draw.choice(DESIGN_CHOICES[name])
    full = design_mod.default() | d
    # the combinations the datapath needs (docs/design.md)
    full["dda_frac_bits"] = max(full["dda_frac_bits"], full["color_frac_bits"])
    full["normal_dda_frac_bits"] = max(full["normal_dda_frac_bits"], full["normal_frac_bits"])
    full["norm_sq_frac_bits"] = min(full["norm_sq_frac_bits"], 2 * full["normal_dda_frac_bits"])
    full["power_lut_bits"] = min(full["power_lut_bits"], full["power_frac_bits"] - 1)
    full["recip_seed_bits"] = min(full["recip_seed_bits"], full["recip_frac_bits"])
    if full["depth_bits"] != "auto":
        full["depth_bits"] = min(full["depth_bits"], full["dda_frac_bits"], full["normal_dda_frac_bits"])
    if full["interp"] == "perspective":
        full["persp_frac_bits"] = min(full["persp_frac_bits"], full["dda_frac_bits"], full["normal_dda_frac_bits"])
    return design_mod.resolve(full)


def _material(draw) -> Material:
    spec = draw.real(0.0, 0.8) if draw.coin(0.6) else 0.0
    return Material(ambient=(draw.real(0, 0.5), draw.real(0, 0.5), draw.real(0, 0.5)),
                    diffuse=(draw.real(0, 0.9), draw.real(0, 0.9), draw.real(0, 0.9)),
                    specular=(spec, spec * draw.real(0.5, 1.0), spec),
                    shininess=float(round(2 ** draw.real(0, 11))))


SHAPE_ARGS = {
    "sphere": lambda dr: {"segments": dr.integer(3, 20), "rings": dr.integer(2, 12), "radius": dr.real(0.3, 1.2)},
    "icosphere": lambda dr: {"subdivisions": dr.integer(0, 2), "radius": dr.real(0.3, 1.2)},
    "torus": lambda dr: {"major": 1.0, "minor": dr.real(0.1, 0.6), "segments": dr.integer(3, 20),
                         "rings": dr.integer(3, 10)},
    "cylinder": lambda dr: {"segments": dr.integer(3, 20), "radius": dr.real(0.2, 1.0), "height": dr.real(0.3, 2.0)},
    "cube": lambda dr: {"size": dr.real(0.3, 2.0)},
    "quad": lambda dr: {"size": dr.real(0.5, 6.0), "tilt_deg": dr.real(-70, 70)},
    "quad_grid": lambda dr: {"nx": dr.integer(1, 6), "ny": dr.integer(1, 6), "size": dr.real(0.5, 40.0),
                             "jitter": dr.real(0.0, 0.4), "seed": dr.integer(0, 9), "tilt_deg": dr.real(-60, 60)},
}


def draw_scene(draw, width: int, height: int) -> Scene:
    ortho = draw.coin(0.3)
    dist = draw.real(1.5, 7.0)
    theta, phi = draw.real(0, 2 * math.pi), draw.real(-1.3, 1.3)
    pos = (dist * math.cos(phi) * math.sin(theta), dist * math.sin(phi), dist * math.cos(phi) * math.cos(theta))
    up = (0.0, 1.0, 0.0) if abs(phi) < 1.2 else (0.0, 0.0, 1.0)
    cam = Camera(position=pos, target=(draw.real(-0.5, 0.5), draw.real(-0.5, 0.5), draw.real(-0.5, 0.5)), up=up,
                 fov_deg=draw.real(25, 100), near=draw.real(0.05, 1.0), far=draw.real(20, 200),
                 viewer="infinite" if ortho or draw.coin(0.7) else "local",
                 projection="orthographic" if ortho else "perspective",
                 ortho_height=draw.real(1.0, 6.0) if ortho else None)
    lights = []
    for _ in range(draw.integer(1, 3)):
        c = (draw.real(0.3, 1), draw.real(0.3, 1), draw.real(0.3, 1))
        if draw.coin(0.4):
            lights.append(Light(type="point", position=(draw.real(-4, 4), draw.real(-4, 4), draw.real(-4, 4)),
                                direction=(0.0, 0.0, -1.0), color=c, intensity=draw.real(0.4, 1.2)))
        else:
            v = (draw.real(-1, 1), draw.real(-1, 1), draw.real(-1, 1))
            if max(abs(t) for t in v) < 1e-3:
                v = (0.0, 0.0, -1.0)
            lights.append(Light(direction=v, color=c, intensity=draw.real(0.4, 1.2)))
    objects = []
    for _ in range(draw.integer(1, 3)):
        kind = draw.choice(list(SHAPE_ARGS) + ["builtin:suzanne"])
        normals = draw.choice(["area", "angle", "average", "file"])
        common = dict(translate=(draw.real(-1, 1), draw.real(-1, 1), draw.real(-1, 1)),
                      rotate_deg=(draw.real(-180, 180), draw.real(-180, 180), draw.real(-180, 180)),
                      shading=draw.choice(["flat", "gouraud", "phong"]), keep_polygons=draw.coin(0.5),
                      material=_material(draw), crease_deg=draw.real(10, 90) if draw.coin(0.3) else None)
        if kind.startswith("builtin:"):
            from .scene import MESHES_DIR

            objects.append(Object(mesh=str(MESHES_DIR / "suzanne.obj"), normals="area" if normals == "file" else normals,
                                  **common))
        else:
            objects.append(Object(shape=kind, shape_args=SHAPE_ARGS[kind](draw), normals=normals, **common))
    amb = draw.real(0, 0.4)
    return Scene(name="corpus", path=None, width=width, height=height, camera=cam, ambient_light=(amb, amb, amb),
                 lights=lights, objects=objects)


def draw_prims(draw, width: int, height: int, guard: float) -> ScreenPrims:
    """Screen-space triangles and convex polygons: ellipse points in order (convex), of any size
    from a sliver to far past the frame (within the guard band), some rows snapped to half
    pixels, some vertices repeated."""
    xs, ys, cols, nrm, offs = [], [], [], [], [0]
    P = draw.integer(1, 8)
    for _ in range(P):
        n = draw.choice([3, 3, 4, 5, 6, 8])
        ang = np.sort([draw.real(0, 2 * math.pi) for _ in range(n)])
        cx, cy = draw.real(-0.2 * width, 1.2 * width), draw.real(-0.2 * height, 1.2 * height)
        rx, ry = math.exp(draw.real(-1, 6.5)), math.exp(draw.real(-1, 6.5))
        rot = draw.real(0, math.pi)
        px, py = rx * np.cos(ang), ry * np.sin(ang)
        x = cx + px * math.cos(rot) - py * math.sin(rot)
        y = cy + px * math.sin(rot) + py * math.cos(rot)
        x, y = np.clip(x, 1 - guard, guard - 1), np.clip(y, 1 - guard, guard - 1)
        if draw.coin(0.3):
            y = np.round(y * 2) / 2
        if draw.coin(0.15):
            x[1], y[1] = x[0], y[0]
        xs += list(x)
        ys += list(y)
        offs.append(offs[-1] + n)
        cols += [(draw.real(0, 1), draw.real(0, 1), draw.real(0, 1)) for _ in range(n)]
        for _ in range(n):
            v = np.array([draw.real(-1, 1), draw.real(-1, 1), draw.real(0.05, 1.5)])
            nrm.append(v / np.linalg.norm(v))
    V = len(xs)
    K = draw.integer(1, 2)
    L = np.array([[draw.real(-1, 1), draw.real(-1, 1), draw.real(0.2, 1)] for _ in range(K)])
    L /= np.linalg.norm(L, axis=1, keepdims=True)
    Hh = L + np.array([0.0, 0.0, 1.0])
    Hh /= np.linalg.norm(Hh, axis=1, keepdims=True)
    shading = np.array([draw.integer(0, 2) for _ in range(P)], np.uint8)
    spec = draw.real(0, 0.6)
    # 1/w of each vertex: up to a ratio of 20 within a primitive, as a receding surface has
    invw = np.array([math.exp(draw.real(-3.0, 0.0)) for _ in range(V)])
    return ScreenPrims(
        width, height, np.array(offs, np.int64), shading, np.array(xs), np.array(ys),
        np.array([draw.real(0.02, 0.98) for _ in range(V)]), np.array(cols),
        np.array([(draw.real(0, 1), draw.real(0, 1), draw.real(0, 1)) for _ in range(P)]), np.array(nrm),
        prim_material=np.zeros(P, np.int32), mat_ambient=np.array([[draw.real(0, 0.3)] * 3]),
        mat_diffuse=np.array([[[draw.real(0, 0.6)] * 3 for _ in range(K)]]),
        mat_specular=np.array([[[spec] * 3 for _ in range(K)]]),
        mat_shininess=np.array([float(draw.choice([1, 2, 5, 16, 40, 200, 1024]))]),
        light_dir=L, light_half=Hh, light_interp=np.zeros(K, bool), vlight=np.zeros((V, K, 3)),
        vhalf=np.zeros((V, K, 3)), invw=invw)


@dataclass
class Outcome:
    kind: str
    design: dict
    silent: int
    coverage_mismatch: int
    max_abs_lsb: int
    checked_pixels: int
    excused_pixels: int
    first_silent: list


def run_case(draw) -> Outcome | None:
    """Draws a case, renders it, checks it. None when the draw puts nothing on screen, or asks
    for a depth unit narrower than the stream turns out to need (a stated refusal: the corpus
    tests frames, not input checks)."""
    width, height = draw.integer(16, 160), draw.integer(16, 120)
    d = draw_design(draw, width, height)
    kind = "stream" if draw.coin(0.4) else "scene"
    ds = design_mod.to_struct(d)
    try:
        prims = draw_prims(draw, width, height, guard_band(d)) if kind == "stream" else screen_primitives(
            draw_scene(draw, width, height), width, height, guard_band(d))
        if prims.prim_offsets.size <= 1:
            return None
        stream = quantise(d, prims, ds)
        r = run_both(ds, stream, width, height)
    except (native.SpanfxError, ValueError) as e:
        # a depth unit that the stream turns out to need, narrower than depth_bits asks
        if "depth_bits" in str(e):
            return None
        raise
    f = Frame(None, d, stream, r.rgb, r.ids, r.ref, r.ref_ids, r.counters, {}, {}, None, r.prim_events,
              r.shade_aux, r.ref_depth)
    fb = bounds_mod.frame_bounds(d, stream, r.ids, r.ref_ids, r.prim_events, r.shade_aux)
    c = bounds_mod.check(f, fb)
    from . import metrics

    m = metrics.shading_error(r.rgb, r.ids, r.ref, r.ref_ids, d["out_bits"], depth_unit=r.counters["busy"]["depth"] > 0)
    return Outcome(kind, d, c["silent_error_pixels"], int(((r.ids >= 0) ^ (r.ref_ids >= 0)).sum()),
                   m["max_abs_lsb"], c["bound"]["pixels_checked"], c["bound"]["excused_pixels"], c["silent_errors"])


def soak(seconds: float, seed0: int = 0, out=sys.stdout) -> int:
    t0 = time.perf_counter()
    n = bad = skipped = 0
    seed = seed0
    while time.perf_counter() - t0 < seconds:
        o = run_case(RngDraw(seed))
        if o is None:
            skipped += 1
        else:
            n += 1
            if o.silent or o.coverage_mismatch:
                bad += 1
                print(f"FAIL seed {seed} ({o.kind}): {o.silent} silent pixels, {o.coverage_mismatch} coverage "
                      f"mismatches; first {o.first_silent[:2]}", file=out, flush=True)
        seed += 1
    dt = time.perf_counter() - t0
    print(f"spanfx soak: {n} cases ({skipped} draws with nothing on screen) in {dt:.1f} s, "
          f"{n / dt:.1f} cases/s, seeds {seed0}..{seed - 1}: {bad} failing", file=out)
    return 1 if bad else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pyharness.corpus",
                                 description="Random frames against the no-silent-error invariant.",
                                 epilog="example: python -m pyharness.corpus --seconds 600 --seed 1000")
    ap.add_argument("--seconds", type=float, default=60.0, help="how long to run (default 60)")
    ap.add_argument("--seed", type=int, default=0, help="first seed (each case is one seed; default 0)")
    a = ap.parse_args(argv)
    return soak(a.seconds, a.seed)


if __name__ == "__main__":
    sys.exit(main())
