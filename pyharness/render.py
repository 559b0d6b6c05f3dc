"""One frame through the model and the reference, and the files that describe it."""

from __future__ import annotations

import ctypes
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import bounds as bounds_mod
from . import design as design_mod
from . import images, metrics, native
from .geometry import guard_band, screen_primitives
from .scene import Scene, load_scene
from .stream import EngineStream, atomic_write, quantise


@dataclass
class Frame:
    scene: Scene
    design: dict
    stream: EngineStream
    model_rgb: np.ndarray   # (H, W, 3) uint16 codes
    model_id: np.ndarray    # (H, W) int32
    ref_rgb: np.ndarray     # (H, W, 3) float64
    ref_id: np.ndarray      # (H, W) int32
    counters: dict
    seconds: dict
    geometry_stats: dict
    gouraud_rgb: np.ndarray | None = None  # Phong scenes: the same primitives Gouraud-shaded by the model
    prim_events: np.ndarray | None = None  # (P,) uint16 event masks of the model (rtl_model/engine.h)
    shade_aux: np.ndarray | None = None    # (H, W, 1 + 4 K) float32: the reference's Phong shading inputs
    ref_depth: bool | None = None          # the reference resolved visibility by exact depth
    # a perspective scene: the model's image interpolated affinely and the perspective-correct
    # reference (affine_vs_perspective), one of each the frame's own when the design asks for it
    affine_rgb: np.ndarray | None = None
    affine_id: np.ndarray | None = None
    persp_ref: np.ndarray | None = None
    persp_ref_id: np.ndarray | None = None


def resolve_design(scene: Scene, overrides: dict | None = None, width: int | None = None,
                   height: int | None = None, where: str = "design") -> dict:
    """Frame size from the scene, then the design overrides, then explicit width/height."""
    frame = {"width": scene.width, "height": scene.height}
    explicit = {k: v for k, v in (("width", width), ("height", height)) if v is not None}
    if where == "design" and getattr(overrides, "source", None):
        where = f"{overrides.source} at {explicit.get('width', (overrides or {}).get('width', scene.width))}x" \
                f"{explicit.get('height', (overrides or {}).get('height', scene.height))}"
    return design_mod.resolve(frame, overrides or {}, explicit, where=where)


def render(scene: Scene | str, overrides: dict | None = None, width: int | None = None,
           height: int | None = None, progress=None, cache: "FrameCache | None" = None,
           gouraud: bool = True, threads: int = 1) -> Frame:
    """One frame of the scene under the design. `cache` reuses what another frame with the same
    scene, size and boundary formats computed (a sweep's rows); `gouraud` False leaves out the
    comparisons: the Gouraud-shaded image of a Phong scene and, of a perspective scene, the other
    interpolation (affine_vs_perspective); `threads` is the model's (the same bits on any
    number)."""
    say = progress or (lambda msg: None)
    if not isinstance(scene, Scene):
        scene = cache.scene(scene) if cache else load_scene(scene)
    d = resolve_design(scene, overrides, width, height)
    ds = design_mod.to_struct(d)
    W, H = d["width"], d["height"]
    t0 = time.perf_counter()
    say(f"geometry: {scene.name} at {W}x{H}")
    guard = guard_band(d)
    prims = cache.prims(scene, W, H, guard, d["interp"]) if cache else screen_primitives(scene, W, H, guard, d["interp"])
    stream = quantise(d, prims, ds, cache.codes if cache else None)
    t1 = time.perf_counter()
    say(f"model: {stream.n_prims} primitives")
    r = run_both(ds, stream, W, H, cache, threads)
    g = None
    if gouraud and np.any(stream.prim_shading == 2):
        say("model, Gouraud-shaded for comparison")
        g = gouraud_instead(ds, stream, W, H, threads)
    f = Frame(scene, d, stream, r.rgb, r.ids, r.ref, r.ref_ids, r.counters,
              {"geometry": t1 - t0, "model": r.t_model, "reference": r.t_ref},
              dict(prims.stats, polygons_split=stream.polygons_split), g,
              r.prim_events, r.shade_aux, r.ref_depth)
    if gouraud and perspective_scene(stream):
        say("the other interpolation, for comparison")
        affine_against_perspective(f, threads)
    return f


def perspective_scene(stream: EngineStream) -> bool:
    """Whether interpolating the stream's attributes affinely and perspective-correctly differ:
    some primitive's vertices have different 1/w."""
    a = stream.arrays
    return bool(np.any((a["invw"] != 1.0) & (a["prim_shading"][np.repeat(np.arange(stream.n_prims),
                                                                          np.diff(a["prim_offsets"]))] != 0)))


def affine_against_perspective(f: Frame, threads: int = 1) -> None:
    """Fills the frame's affine image and perspective-correct reference: the design's own where it
    has one, else the model (or the reference) on the same stream with the other `interp`."""
    W, H = f.design["width"], f.design["height"]
    if f.design["interp"] == "affine":
        f.affine_rgb, f.affine_id = f.model_rgb, f.model_id
        f.persp_ref, f.persp_ref_id = _reference(design_mod.reference_struct(f.design, interp="perspective"),
                                                 f.stream, W, H)[:2]
    else:
        alt = design_mod.to_struct(dict(f.design, interp="affine"))
        f.affine_rgb, f.affine_id = run_model(alt, f.stream, W, H, "model (affine comparison)", threads=threads)[:2]
        f.persp_ref, f.persp_ref_id = f.ref_rgb, f.ref_id


class FrameCache:
    """What frames of many designs on the same scenes share, computed once per process: the
    scenes, their screen-space primitives per size and guard band, and the reference per input.

    The reference is looked up by a digest of everything it reads (REFERENCE_INPUTS, the design
    fields and stream arrays csrc/reference.c takes), so a design that moves a vertex's code, or
    asks for another depth function, gets its own. `codes` is quantise's memo: each boundary
    array's codes per format. Cached arrays are read-only: a caller that wrote into one would
    change every later frame. The primitives are kept for the cache's life, so the ids in the
    memo's keys and in a stream's `source` stay theirs."""

    def __init__(self, max_references: int = 4):
        self._scenes: dict = {}
        self._prims: dict = {}
        self._refs: dict = {}
        self._digests: dict = {}  # a stream source's digest of the arrays the reference reads
        self.codes: dict = {}
        self.max_references = max_references

    def scene(self, name: str) -> Scene:
        if name not in self._scenes:
            self._scenes[name] = load_scene(name)
        return self._scenes[name]

    def prims(self, scene: Scene, W: int, H: int, guard: float, interp: str = "affine"):
        key = (id(scene), W, H, guard, interp)
        if key not in self._prims:
            p = screen_primitives(scene, W, H, guard, interp)
            for v in vars(p).values():
                if isinstance(v, np.ndarray):
                    v.flags.writeable = False
            self._prims[key] = (scene, p)  # the scene kept alive: its id stays its own
        return self._prims[key][1]

    def reference(self, ds, stream: EngineStream, compute):
        arrays = None
        if stream.source is not None:
            # the arrays the reference reads are equal in streams of one source (quantise)
            arrays = self._digests.get(stream.source)
            if arrays is None:
                arrays = self._digests[stream.source] = arrays_digest(stream)
        key = reference_digest(ds, stream, arrays)
        hit = self._refs.pop(key, None)
        if hit is None:
            hit = compute()
            for v in hit:
                if isinstance(v, np.ndarray):
                    v.flags.writeable = False
            if len(self._refs) >= self.max_references:
                self._refs.pop(next(iter(self._refs)))
        self._refs[key] = hit  # most recently used last
        return hit


# What csrc/reference.c reads: these design fields, these stream code arrays, and the float
# side of the stream (StreamFloat). tests/test_render_cache.py changes everything else and finds
# the reference unchanged.
REFERENCE_DESIGN_FIELDS = ("width", "height", "subpixel_bits", "depth_test", "depth_func", "shade_model", "interp")
REFERENCE_CODE_ARRAYS = ("prim_offsets", "prim_shading", "xq", "yq", "prim_material", "light_interp",
                         "mat_shininess")
REFERENCE_FLOAT_ARRAYS = ("color", "flat_color", "normal", "mat_ambient", "mat_diffuse", "mat_specular",
                          "light_dir", "light_half", "vlight", "vhalf", "z", "invw")


def arrays_digest(stream: EngineStream) -> str:
    """The digest of the stream arrays the reference reads."""
    import hashlib

    h = hashlib.blake2b(digest_size=20)
    for k in REFERENCE_CODE_ARRAYS + REFERENCE_FLOAT_ARRAYS:
        v = stream.arrays[k]
        h.update(f"{k}{v.dtype.str}{v.shape}".encode())
        h.update(np.ascontiguousarray(v).data)
    return h.hexdigest()


def reference_digest(ds, stream: EngineStream, arrays: str | None = None) -> str:
    """The digest of everything the reference reads; `arrays` the stream's arrays_digest, when
    the caller has it."""
    import hashlib

    d = design_mod.from_struct(ds)
    h = hashlib.blake2b(repr([(k, d[k]) for k in REFERENCE_DESIGN_FIELDS]).encode(), digest_size=20)
    h.update((arrays or arrays_digest(stream)).encode())
    return h.hexdigest()


def run_model(ds, stream: EngineStream, W: int, H: int, what: str = "model", events: bool = False,
              threads: int = 1):
    """The model alone on a stream: (codes, primitive ids, raw counters), and with `events` each
    primitive's event mask (rtl_model/engine.h) as a fourth item. `threads` draws the frame on
    that many threads, to the same bits."""
    L = native.lib()
    rgb = np.empty((H, W, 3), np.uint16)
    ids = np.empty((H, W), np.int32)
    raw = native.new_counters()
    err = native.errbuf()
    ev = np.zeros(max(stream.n_prims, 1), np.uint16)
    native.check(L.spanfx_render_threads(ds, stream.c_view(), native.ptr(rgb), native.ptr(ids), native.ptr(raw),
                                         native.ptr(ev) if events else None, int(threads), err, len(err)), err, what)
    return (rgb, ids, raw, ev[:stream.n_prims]) if events else (rgb, ids, raw)


@dataclass
class Run:
    """The model and the reference on one stream."""

    rgb: np.ndarray
    ids: np.ndarray
    ref: np.ndarray
    ref_ids: np.ndarray
    counters: dict
    t_model: float
    t_ref: float
    prim_events: np.ndarray
    shade_aux: np.ndarray | None
    ref_depth: bool


def run_both(ds, stream: EngineStream, W: int, H: int, cache: FrameCache | None = None, threads: int = 1) -> Run:
    """Runs the model (with its per-primitive events) and the reference (with the shading inputs
    of Phong pixels, which the per-pixel bound reads) on a stream; the reference from `cache`
    when it holds one for the same inputs (then its time is 0)."""
    t0 = time.perf_counter()
    rgb, ids, raw, ev = run_model(ds, stream, W, H, events=True, threads=threads)
    t1 = time.perf_counter()
    compute = lambda: _reference(ds, stream, W, H)  # noqa: E731
    ref, ref_ids, aux, depth = cache.reference(ds, stream, compute) if cache else compute()
    t2 = time.perf_counter()
    counters = native.counters_to_dict(raw)
    counters["sat"]["input"] += stream.input_saturations
    return Run(rgb, ids, ref, ref_ids, counters, t1 - t0, t2 - t1, ev, aux, depth)


def _reference(ds, stream: EngineStream, W: int, H: int) -> tuple:
    L = native.lib()
    err = native.errbuf()
    ref = np.empty((H, W, 3), np.float64)
    ref_ids = np.empty((H, W), np.int32)
    aux = None
    if np.any(stream.prim_shading == 2):
        aux = np.empty((H, W, 1 + 4 * stream.arrays["light_dir"].shape[0]), np.float32)
    info = native.ReferenceInfo(native.ptr(aux) if aux is not None else None, 0)
    view, fview = stream.c_view(), stream.c_float_view()
    native.check(L.spanfx_reference_aux(ds, view, fview, native.ptr(ref), native.ptr(ref_ids), ctypes.byref(info),
                                        err, len(err)), err, "reference")
    return ref, ref_ids, aux, bool(info.depth)


def model_and_reference(ds, stream: EngineStream, W: int, H: int):
    """Runs the model and the reference on a stream: (model codes, model ids, reference,
    reference ids, counters, model seconds, reference seconds)."""
    r = run_both(ds, stream, W, H)
    return r.rgb, r.ids, r.ref, r.ref_ids, r.counters, r.t_model, r.t_ref


def gouraud_instead(ds, stream: EngineStream, W: int, H: int, threads: int = 1) -> np.ndarray:
    """The model's image of the same stream with every Phong primitive Gouraud-shaded (vertex
    colours lit by the host): what a Gouraud engine would show of a Phong scene."""
    alt = EngineStream(stream.width, stream.height, dict(stream.arrays), stream.formats)
    alt.arrays["prim_shading"] = np.where(stream.prim_shading == 2, 1, stream.prim_shading).astype(np.uint8)
    return run_model(ds, alt, W, H, "model (Gouraud comparison)", threads=threads)[0]


def shading_error_of(f: Frame) -> dict:
    """The frame's shading error (metrics.shading_error), told whether the chip had a depth unit."""
    return metrics.shading_error(f.model_rgb, f.model_id, f.ref_rgb, f.ref_id, f.design["out_bits"],
                                 depth_unit=f.counters["busy"]["depth"] > 0)


def frame_bounds(f: Frame) -> bounds_mod.FrameBounds:
    """The design's bound at every pixel of the frame (pyharness/bounds.py)."""
    return bounds_mod.frame_bounds(f.design, f.stream, f.model_id, f.ref_id, f.prim_events, f.shade_aux)


SHADING_NAMES = {0: "flat", 1: "Gouraud", 2: "Phong"}


def worst_pixels(f: Frame, fb: bounds_mod.FrameBounds, n: int = 5) -> list[dict]:
    """The n pixels of largest error both sides drew, worst first: where, which primitive and
    how it is shaded, the channel, the model's code against the reference, the design's bound
    there, and the engine's events of that primitive (what to look at first)."""
    bits = f.design["out_bits"]
    _, code = metrics.reference_codes(f.ref_rgb, bits)
    both = (f.model_id >= 0) & (f.ref_id >= 0)
    err = np.where(both[:, :, None], np.abs(f.model_rgb.astype(np.float64) - code), -1.0)
    flat = err.reshape(-1)
    k = min(n, int((flat > 0).sum()))
    if k == 0:
        return []
    top = np.argpartition(-flat, k - 1)[:k]
    top = top[np.lexsort((top, -flat[top]))]
    W = f.model_id.shape[1]
    out = []
    for t in top:
        y, rem = divmod(int(t), 3 * W)
        x, c = divmod(rem, 3)
        p = int(f.model_id[y, x])
        ev = int(fb.prim_events[p]) if p < fb.prim_events.size else 0
        b = fb.bound[y, x, c]
        out.append({"x": x, "y": y, "primitive": p, "shading": SHADING_NAMES.get(int(f.stream.prim_shading[p]), "?"),
                    "channel": "rgb"[c], "model_code": int(f.model_rgb[y, x, c]),
                    "reference": round(float(f.ref_rgb[y, x, c]) * (2 ** bits - 1), 4),
                    "error_lsb": int(flat[t]), "same_primitive": bool(f.ref_id[y, x] == p),
                    "bound_lsb": None if not np.isfinite(b) else round(float(b), 3),
                    "events": bounds_mod.event_names(ev)})
    return out


def row_metrics(f: Frame, flip: bool = False) -> dict:
    """The figures of a sweep row: the shading error and the no-silent-error count (its bound
    evaluated only where an error could exceed it: bounds.silent_errors), the cycles and the
    area. frame_metrics gives the whole of metrics.json."""
    d = f.design
    m, over = metrics.frame_errors(f.model_rgb, f.model_id, f.ref_rgb, f.ref_id, d["out_bits"],
                                   depth_unit=f.counters["busy"]["depth"] > 0, over_lsb=bounds_mod.min_bound(d))
    if flip:
        m.update(metrics.flip_figures(f.model_rgb, f.ref_rgb, d["out_bits"]))
    m.update(bounds_mod.silent_errors(f, over))
    m.update(metrics.cost_figures(f.counters, d))
    m.update(metrics.area_figures(design_mod.to_struct(d), f.stream))
    return m


def frame_metrics(f: Frame, flip: bool = True, worst: bool = True) -> dict:
    m = shading_error_of(f)
    if flip:
        m.update(metrics.flip_figures(f.model_rgb, f.ref_rgb, f.design["out_bits"]))
    fb = frame_bounds(f)
    m.update(bounds_mod.check(f, fb))
    if worst:
        m["worst_pixels"] = worst_pixels(f, fb)
    m["reference_visibility"] = "depth" if f.ref_depth else "stream order"
    m.update(metrics.cost_figures(f.counters, f.design))
    m.update(metrics.area_figures(design_mod.to_struct(f.design), f.stream))
    m["sim_seconds"] = {k: round(v, 6) for k, v in f.seconds.items()}
    m["design"] = f.design
    from . import provenance

    # the values "auto" fields resolve to (coord_int_bits from the frame, depth_bits from the
    # accumulators): a reader of metrics.json should not have to derive them
    r = provenance.resolved_design(f.design)
    m["design_resolved"], m["design_auto_fields"] = r["design"], r["auto_fields"]
    m["scene"] = {
        "name": f.scene.name,
        "path": str(f.scene.path) if f.scene.path else None,
        "description": f.scene.description,
        "width": f.design["width"],
        "height": f.design["height"],
        "primitives": f.stream.n_prims,
        "geometry": f.geometry_stats,
    }
    keys = ("max_abs_lsb", "mean_abs_lsb", "rms_lsb", "psnr_db", "exact_fraction", "within_1lsb_fraction")
    if f.gouraud_rgb is not None:
        g = metrics.shading_error(f.gouraud_rgb, f.model_id, f.ref_rgb, f.ref_id, f.design["out_bits"])
        m["gouraud_vs_phong_reference"] = {k: g[k] for k in keys}
    if f.affine_rgb is not None:
        # what affine interpolation costs on this scene: the model's affine image against the
        # perspective-correct reference (and, for the same design, the perspective model's error)
        a = metrics.shading_error(f.affine_rgb, f.affine_id, f.persp_ref, f.persp_ref_id, f.design["out_bits"],
                                  depth_unit=f.counters["busy"]["depth"] > 0)
        m["affine_vs_perspective"] = {k: a[k] for k in keys}
        m["affine_vs_perspective"]["interp"] = f.design["interp"]
    m["error_map_legend"] = images.legend()
    return m


RENDER_FILES = ("fixed.png", "fixed.tif", "reference.exr", "reference.png", "error.png", "gouraud.png", "gouraud_error.png",
                "affine.png", "affine_error.png", "stream.npz", "metrics.json")


def write_outputs(f: Frame, out: str | Path) -> dict:
    """Writes fixed.png (and fixed.tif at 10/12 bits), reference.exr, error.png, metrics.json
    and stream.npz as one output set (outset.py: the old set stays whole until the new one
    replaces it). Returns the metrics."""
    from . import provenance
    from .outset import OutputSet

    bits = f.design["out_bits"]
    m = frame_metrics(f)
    m["provenance"] = provenance.record([f.scene], f.design)
    with OutputSet(out, "render", RENDER_FILES) as s:
        o = s.path
        images.write_codes(o / "fixed.png", f.model_rgb, bits)
        if bits in (10, 12):
            images.write_codes_tiff(o / "fixed.tif", f.model_rgb, bits)
        images.write_exr(o / "reference.exr", f.ref_rgb)
        # the reference as the chip's codes would show it: correctly rounded, beside fixed.png
        images.write_codes(o / "reference.png", metrics.reference_codes(f.ref_rgb, bits)[1].astype(np.uint16), bits)
        images.write_error_map(o / "error.png",
                               metrics.error_lsb_map(f.model_rgb, f.model_id, f.ref_rgb, f.ref_id, bits))
        if f.gouraud_rgb is not None:
            images.write_codes(o / "gouraud.png", f.gouraud_rgb, bits)
            images.write_error_map(o / "gouraud_error.png",
                                   metrics.error_lsb_map(f.gouraud_rgb, f.model_id, f.ref_rgb, f.ref_id, bits))
        if f.affine_rgb is not None:
            images.write_codes(o / "affine.png", f.affine_rgb, bits)
            images.write_error_map(o / "affine_error.png",
                                   metrics.error_lsb_map(f.affine_rgb, f.affine_id, f.persp_ref, f.persp_ref_id, bits))
        f.stream.save_npz(o / "stream.npz")
        text = json.dumps(m, indent=2) + "\n"
        atomic_write(o / "metrics.json", lambda fh: fh.write(text.encode()))
        s.commit(m["provenance"])
    return m
