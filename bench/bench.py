"""spanfx benchmark (`make bench`): throughput of the bit-accurate model and of the reference,
against Mesa llvmpipe drawing the same stream on one thread (bench/peer_gl.py, the ratio per
case, in the same run), scaling with pixels and triangles, a fixed-point Python peer, and a
1,000-row sweep.

Times are medians of several runs of the C calls alone (the stream is built and quantised
before the clock starts), on one thread. Writes bench/results.json and bench/results.md and
prints the table. Environment: SPANFX_BENCH_QUICK=1 runs fewer repetitions and a smaller sweep.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# numpy's BLAS thread pool would spin on the second core of a 2-core machine and slow the
# single-threaded C calls measured here; nothing below uses BLAS.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pyharness import design as design_mod  # noqa: E402
from pyharness import native  # noqa: E402
from pyharness.geometry import ScreenPrims, screen_primitives  # noqa: E402
from pyharness.scene import load_scene  # noqa: E402
from pyharness.stream import quantise  # noqa: E402

QUICK = os.environ.get("SPANFX_BENCH_QUICK") == "1"
REPS = 3 if QUICK else 5
# the host's speed swings by up to 2x between rounds of under a second (teapot_phong's ratio ran
# from 0.94 to 1.87 in one bench of five rounds of 0.4 s a side): a median of many short rounds
PEER_ROUNDS = 1 if QUICK else 9
PEER_SECONDS = 0.1 if QUICK else 0.4  # the rounds' time, at least PEER_ROUNDS times this
PEER_BLOCK = 5  # each side's frames in a round, the first dropped
NORM_METHODS = ("exact", "none", "taylor1", "taylor2", "lut", "lut_lerp", "lut_nr")


# spanfx_span_kernel: what draws the fitting Gouraud and flat rows on this processor
SPAN_KERNELS = {2: "AVX-512 (rtl_model/span512.h)", 1: "AVX2 (rtl_model/span256.h, spans of 16 or more)",
                0: "the scalar loop"}


def machine() -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cc = subprocess.run(["cc", "--version"], capture_output=True, text=True).stdout.splitlines()[:1]
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "compiler": cc[0] if cc else "cc",
            "flags": "-std=c11 -O3 -falign-loops=32 -fPIC (Makefile); the stage loops built per x86-64 level, "
                     "picked at load (SPANFX_VECTORISED)",
            "library": str(native.library_path()), "git_revision": rev,
            "span_kernel": SPAN_KERNELS.get(int(native.lib().spanfx_span_kernel()), "?"),
            "stage_kernels": stage_kernels(int(native.lib().spanfx_stage_kernels()))}


# spanfx_stage_kernels: the AVX2 kernels of the Phong stages and the depth writes, by bit
STAGE_KERNELS = ((1, "normaliser (rtl_model/norm256.h)"), (2, "shader (shade256.h)"),
                 (4, "depth block writes (depth256.h)"))


def stage_kernels(bits: int) -> str:
    names = [name for bit, name in STAGE_KERNELS if bits & bit]
    return "AVX2 " + ", ".join(names) if names else "none (the block loops)"


def full_screen(W: int, H: int, shading: int) -> ScreenPrims:
    x = np.array([0, W, 0, W, W, 0], float)
    y = np.array([0, 0, H, 0, H, H], float)
    col = np.array([[0.1, 0.2, 0.3], [0.9, 0.5, 0.1], [0.3, 0.8, 0.6]] * 2)
    n = np.array([[0.3, 0.2, 0.93], [-0.4, 0.1, 0.91], [0.1, -0.5, 0.86]] * 2)
    n /= np.linalg.norm(n, axis=1)[:, None]
    return ScreenPrims(W, H, np.array([0, 3, 6]), np.full(2, shading, np.uint8), x, y, np.zeros(6), col,
                       np.full((2, 3), 0.5), n, prim_material=np.zeros(2, np.int32), mat_ambient=np.array([[0.1] * 3]),
                       mat_diffuse=np.array([[[0.6] * 3]]), mat_specular=np.array([[[0.4] * 3]]),
                       mat_shininess=np.array([32.0]), light_dir=np.array([[0, 0, 1.0]]),
                       light_half=np.array([[0, 0, 1.0]]))


def triangle_grid(n_tri: int, W: int, H: int) -> ScreenPrims:
    """About n_tri triangles tiling the whole W x H screen (fixed covered area)."""
    q = max(1, int(round(math.sqrt(n_tri / 2 * W / H))))
    r = max(1, int(round(n_tri / 2 / q)))
    xs, ys = np.linspace(0, W, q + 1), np.linspace(0, H, r + 1)
    gx, gy = np.meshgrid(xs, ys)
    a = np.stack([gx[:-1, :-1], gy[:-1, :-1]], -1).reshape(-1, 2)
    b = np.stack([gx[:-1, 1:], gy[:-1, 1:]], -1).reshape(-1, 2)
    c = np.stack([gx[1:, 1:], gy[1:, 1:]], -1).reshape(-1, 2)
    d = np.stack([gx[1:, :-1], gy[1:, :-1]], -1).reshape(-1, 2)
    tri = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    P = tri.shape[0]
    rng = np.random.default_rng(1)
    return ScreenPrims(W, H, np.arange(0, 3 * P + 1, 3), np.ones(P, np.uint8), tri[:, :, 0].ravel(),
                       tri[:, :, 1].ravel(), np.zeros(3 * P), rng.uniform(0, 1, (3 * P, 3)), np.full((P, 3), 0.5),
                       np.tile([0, 0, 1.0], (3 * P, 1)))


def timed(prims: ScreenPrims, overrides: dict, reps: int = REPS, reference: bool = True, peer: bool = False) -> dict:
    W, H = prims.width, prims.height
    d = design_mod.resolve(overrides, {"width": W, "height": H})
    ds = design_mod.to_struct(d)
    s = quantise(d, prims, ds)
    L = native.lib()
    view, fview = s.c_view(), s.c_float_view()
    rgb, ids = np.empty((H, W, 3), np.uint16), np.empty((H, W), np.int32)
    raw, err = native.new_counters(), native.errbuf()
    def model_times(n, min_seconds=0.0):
        out, start = [], time.perf_counter()
        while len(out) < n or time.perf_counter() - start < min_seconds:
            t0 = time.perf_counter()
            native.check(L.spanfx_render(ds, view, native.ptr(rgb), native.ptr(ids), native.ptr(raw), err, len(err)),
                         err, "model")
            out.append(time.perf_counter() - t0)
        return out

    tm = model_times(reps)
    cnt = native.counters_to_dict(raw)
    shaded = cnt["pixels_shaded"]
    out = {"pixels_shaded": shaded, "primitives": s.n_prims, "spans": cnt["spans"], "model_s": float(np.median(tm)),
           "model_mpix_s": shaded / np.median(tm) / 1e6, "model_best_mpix_s": shaded / min(tm) / 1e6}
    if reference:
        ref, rids = np.empty((H, W, 3)), np.empty((H, W), np.int32)
        tr = []
        for _ in range(max(1, reps - 2)):
            t0 = time.perf_counter()
            native.check(L.spanfx_reference(ds, view, fview, native.ptr(ref), native.ptr(rids), err, len(err)), err,
                         "reference")
            tr.append(time.perf_counter() - t0)
        out.update(reference_s=float(np.median(tr)), reference_mpix_s=shaded / np.median(tr) / 1e6)
    if peer:
        # the machine's speed drifts within a second (a shared host): the model and the peer
        # take turns block by block, the peer kept drawing in a process of its own, and the
        # ratio is the median of the rounds' ratios; the first frame of each block is dropped
        # (its caches are the other side's), as bench/ab.py does
        with PeerSession(prims) as ps:
            rounds, start = [], time.perf_counter()
            while ps.ok and (len(rounds) < PEER_ROUNDS or time.perf_counter() - start < PEER_SECONDS * PEER_ROUNDS):
                t_model = float(np.median(model_times(PEER_BLOCK)[1:]))
                t_peer = ps.frames(PEER_BLOCK)
                if t_peer is None:
                    break
                rounds.append(float(np.median(t_peer[1:])) / t_model)
            g = ps.done()
        img = g.pop("image", None)
        if img is not None:
            # the same work: the peer's frame against the model's, in 8-bit codes
            model8 = np.rint(rgb.astype(np.float64) / (2 ** d["out_bits"] - 1) * 255)
            diff = np.abs(model8 - img.astype(np.float64)).max(axis=2)
            drawn = ids >= 0
            g["agree_within_2_codes"] = float((diff[drawn] <= 2).mean()) if drawn.any() else 1.0
        out["llvmpipe"] = g
        if "error" not in g:
            # the same stream drawn by both: the ratio of their frame times
            out["ratio_to_llvmpipe"] = float(np.median(rounds))
            out["ratio_rounds"] = rounds
    return out


def thread_speedup(prims: ScreenPrims, overrides: dict, threads: int = 2, rounds: int = 6 if QUICK else 12,
                   block: int = 6) -> dict:
    """One thread against `threads` on the same stream (spanfx_render_threads): blocks of `block`
    calls take turns, so that both see the same machine while each block draws into buffers it
    has warmed (calls interleaved one by one would each start from the other's cache); the
    first call of a block is not counted. Medians, and whether the frames and counters agree."""
    W, H = prims.width, prims.height
    d = design_mod.resolve(overrides, {"width": W, "height": H})
    ds = design_mod.to_struct(d)
    s = quantise(d, prims, ds)
    L = native.lib()
    view = s.c_view()
    out_rgb = {t: np.empty((H, W, 3), np.uint16) for t in (1, threads)}
    out_ids = {t: np.empty((H, W), np.int32) for t in (1, threads)}
    raw = {t: native.new_counters() for t in (1, threads)}
    err = native.errbuf()
    tm = {1: [], threads: []}
    for r in range(rounds):
        for t in ((1, threads) if r % 2 == 0 else (threads, 1)):
            for k in range(block):
                t0 = time.perf_counter()
                native.check(L.spanfx_render_threads(ds, view, native.ptr(out_rgb[t]), native.ptr(out_ids[t]),
                                                     native.ptr(raw[t]), None, t, err, len(err)), err, "model")
                if k:
                    tm[t].append(time.perf_counter() - t0)
    one, many = float(np.median(tm[1])), float(np.median(tm[threads]))
    same = (np.array_equal(out_rgb[1], out_rgb[threads]) and np.array_equal(out_ids[1], out_ids[threads])
            and np.array_equal(raw[1], raw[threads]))
    return {"threads": threads, "one_thread_s": one, "threads_s": many, "speedup": one / many, "identical": same}


def peer_stream(prims: ScreenPrims, f: Path) -> None:
    """The stream as bench/peer_gl.py reads it"""
    P = prims.prim_offsets.size - 1
    phong = bool(np.any(np.asarray(prims.prim_shading) == 2))
    np.savez(f, width=prims.width, height=prims.height, phong=phong, prim_offsets=np.asarray(prims.prim_offsets),
             x=np.asarray(prims.x, float), y=np.asarray(prims.y, float), z=np.asarray(prims.z, float),
             color=np.asarray(prims.color, float), normal=np.asarray(prims.normal, float),
             prim_material=np.asarray(prims.prim_material if prims.prim_material is not None else np.zeros(P)),
             mat_ambient=np.asarray(prims.mat_ambient), mat_diffuse=np.asarray(prims.mat_diffuse),
             mat_specular=np.asarray(prims.mat_specular), mat_shininess=np.asarray(prims.mat_shininess, float),
             light_dir=np.asarray(prims.light_dir), light_half=np.asarray(prims.light_half))


PEER_ENV = {"LP_NUM_THREADS": "1", "GALLIUM_DRIVER": "llvmpipe", "LIBGL_ALWAYS_SOFTWARE": "1"}


class PeerSession:
    """Mesa llvmpipe on one thread, kept drawing the same screen-space stream in a process of
    its own (bench/peer_gl.py --serve: its environment is set before Mesa loads), a block of
    frames at a time. `ok` turns false, with the error kept, when it fails; done() gives
    the median and best frame times over every frame it drew, the fragments that passed its
    depth test, its renderer and its image."""

    def __init__(self, prims: ScreenPrims):
        self._tmp = tempfile.TemporaryDirectory()
        self.f = Path(self._tmp.name) / "stream.npz"
        peer_stream(prims, self.f)
        self.error = None
        self.proc = subprocess.Popen([sys.executable, str(ROOT / "bench" / "peer_gl.py"), str(self.f), "--serve"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     env={**os.environ, **PEER_ENV})
        self._expect("ready")

    @property
    def ok(self) -> bool:
        return self.error is None

    def _line(self) -> str | None:
        line = self.proc.stdout.readline()
        if not line:
            err = self.proc.stderr.read().strip().splitlines()
            self.error = err[-1] if err else "llvmpipe peer failed"
            return None
        return line.strip()

    def _expect(self, word: str) -> None:
        line = self._line()
        if line is not None and line != word:
            self.error = f"llvmpipe peer said {line!r}"

    def frames(self, n: int) -> list[float] | None:
        if not self.ok:
            return None
        self.proc.stdin.write(f"{n}\n")
        self.proc.stdin.flush()
        line = self._line()
        return json.loads(line) if line is not None else None

    def done(self) -> dict:
        if self.ok:
            self.proc.stdin.write("done\n")
            self.proc.stdin.flush()
            line = self._line()
        if not self.ok:
            return {"error": self.error}
        out = json.loads(line)
        out["image"] = np.load(self.f.with_suffix(".image.npy"))
        out["mpix_s"] = out["fragments"] / out["seconds"] / 1e6
        return out

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        self._tmp.cleanup()


def build_lib(name: str):
    """A variant of the model library from the Makefile: libspanfx_nocount.so (counters compiled
    out, rtl_model/counters.h), libspanfx_native.so (-march=native) or libspanfx_portable.so (the baseline
    version of the stage loops only)."""
    path = ROOT / "build" / name
    if not path.is_file():
        subprocess.run(["make", "-s", f"build/{name}"], cwd=ROOT, check=True)
    return native.load(path)


def compare_builds(prims: ScreenPrims, overrides: dict, reps: int = 2 * REPS + 1,
                   other: str = "libspanfx_nocount.so") -> dict:
    """The model with and without counters (or against another build, `other`) on the same
    stream in this process, calls interleaved (alternating which goes first) so that both see
    the same machine; the cost is the relative difference of the medians."""
    W, H = prims.width, prims.height
    d = design_mod.resolve(overrides, {"width": W, "height": H})
    ds = design_mod.to_struct(d)
    s = quantise(d, prims, ds)
    view = s.c_view()
    libs = {"with": native.lib(), "without": build_lib(other)}
    # one pair of output arrays for both, so that both write the same pages (a memory-bound span
    # loop otherwise measures where each array happens to sit); each build's last image is kept
    rgb, ids = np.empty((H, W, 3), np.uint16), np.empty((H, W), np.int32)
    last = {}
    raw, err = native.new_counters(), native.errbuf()
    tm = {k: [] for k in libs}
    for r in range(reps):
        for k in (("with", "without") if r % 2 == 0 else ("without", "with")):  # ABBA: no order bias
            L = libs[k]
            t0 = time.perf_counter()
            native.check(L.spanfx_render(ds, view, native.ptr(rgb), native.ptr(ids), native.ptr(raw), err, len(err)),
                         err, f"model {k} counters")
            tm[k].append(time.perf_counter() - t0)
            last[k] = (rgb.copy(), ids.copy())
    if not (np.array_equal(last["with"][0], last["without"][0]) and np.array_equal(last["with"][1], last["without"][1])):
        raise RuntimeError(f"the model of {other} drew a different image")
    med = {k: float(np.median(v)) for k, v in tm.items()}
    px = W * H
    return {"with_mpix_s": px / med["with"] / 1e6, "without_mpix_s": px / med["without"] / 1e6,
            "cost_percent": 100.0 * (med["with"] - med["without"]) / med["without"]}


# The cases compare_builds runs, by name, so that a fresh process can be told which
COMPARED = {"Gouraud": (1, {}), "Phong lut_nr, Blinn, power lut": (2, {"power_method": "lut"})}


def counters_cost(case: str, other: str = "libspanfx_nocount.so", processes: int = 3 if QUICK else 7) -> dict:
    """compare_builds in several fresh processes, and the median of their figures. Each process
    loads the two libraries at other addresses, and on this VM that alone moves one build
    against the other by several per cent from process to process (the spread is reported),
    while runs within a process agree; one process would report its draw of the layout."""
    runs = []
    for _ in range(processes):
        out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--compare", case, other],
                             cwd=ROOT, check=True, capture_output=True, text=True).stdout
        runs.append(json.loads(out.strip().splitlines()[-1]))
    costs = [r["cost_percent"] for r in runs]
    return {"with_mpix_s": float(np.median([r["with_mpix_s"] for r in runs])),
            "without_mpix_s": float(np.median([r["without_mpix_s"] for r in runs])),
            "cost_percent": float(np.median(costs)), "cost_min_percent": min(costs),
            "cost_max_percent": max(costs), "processes": processes, "process_costs_percent": costs}


def stage_costs(rounds: int = 3) -> dict:
    """The Phong stage units alone (bench/stages.c), built with counters and without, run in
    alternation; the best of the rounds per unit, in ns per pixel."""
    runs = {"with": [], "without": []}
    for _ in range(rounds):
        for key, prog in (("with", "bench_stages"), ("without", "bench_stages_nocount")):
            if not (ROOT / "build" / prog).is_file():
                subprocess.run(["make", "-s", f"build/{prog}"], cwd=ROOT, check=True)
            out = subprocess.run([str(ROOT / "build" / prog)], check=True, capture_output=True, text=True).stdout
            runs[key].append(json.loads(out))
    units = runs["with"][0].keys()
    return {u: {"with_ns": min(r[u] for r in runs["with"]), "without_ns": min(r[u] for r in runs["without"])}
            for u in units}


def scene_prims(name: str, W: int, H: int) -> ScreenPrims:
    return screen_primitives(load_scene(name), W, H)


def fit_exponent(xs, ts) -> float:
    return float(np.polyfit(np.log(xs), np.log(ts), 1)[0])


def peer_fxpmath(n_rows: int = 64, n_px: int = 1920) -> dict:
    """The same Gouraud span (3 channels, wrap-around sQ6.24 adders, 8-bit half-up output) in
    fxpmath, vectorised over the span, against the model on the same pixels."""
    from fxpmath import Fxp

    rng = np.random.default_rng(2)
    start = rng.uniform(0.1, 0.4, (n_rows, 3))
    step = rng.uniform(-1e-4, 3e-4, (n_rows, 3))
    t0 = time.perf_counter()
    for r in range(n_rows):
        for ch in range(3):
            k = Fxp(np.arange(n_px), signed=True, n_word=16, n_frac=0)
            g = Fxp(step[r, ch], signed=True, n_word=31, n_frac=24, overflow="wrap")
            c0 = Fxp(start[r, ch], signed=True, n_word=31, n_frac=24, overflow="wrap")
            v = Fxp(c0 + k * g, signed=True, n_word=31, n_frac=24, overflow="wrap", rounding="floor")
            Fxp(v * 255 + 0.5, signed=False, n_word=8, n_frac=0, overflow="saturate", rounding="floor")
    t_py = time.perf_counter() - t0
    pixels = n_rows * n_px
    xy = []
    for r in range(n_rows):  # one-pixel-high spans: two triangles per row
        xy += [[[0, r], [n_px, r], [0, r + 1]], [[n_px, r], [n_px, r + 1], [0, r + 1]]]
    xy = np.array(xy, float)
    P = xy.shape[0]
    prims = ScreenPrims(n_px, n_rows, np.arange(0, 3 * P + 1, 3), np.ones(P, np.uint8), xy[:, :, 0].ravel(),
                        xy[:, :, 1].ravel(), np.zeros(3 * P), rng.uniform(0, 1, (3 * P, 3)), np.full((P, 3), 0.5),
                        np.tile([0, 0, 1.0], (3 * P, 1)))
    m = timed(prims, {}, reps=REPS, reference=False)
    return {"pixels": pixels, "fxpmath_s": t_py, "fxpmath_mpix_s": pixels / t_py / 1e6,
            "model_mpix_s": m["model_mpix_s"], "ratio_model_over_fxpmath": m["model_mpix_s"] / (pixels / t_py / 1e6)}


def sweep_bench(rows: int) -> dict:
    from pyharness import sweep

    text = f"""
[space]
sampling = "random"
samples = {rows // 2}
seed = 7
scenes = ["teapot", "teapot_phong"]
batch = 8
[axes]
dda_frac_bits = {{ min = 14, max = 28, step = 1 }}
color_frac_bits = {{ min = 8, max = 14, step = 1 }}
norm_method = ["taylor2", "lut", "lut_lerp", "lut_nr"]
norm_lut_bits = [4, 5, 6, 7, 8]
power_method = ["lut", "lut_lerp", "squaring"]
unit_frac_bits = {{ min = 8, max = 14, step = 1 }}
[[constraints]]
expr = "dda_frac_bits >= color_frac_bits"
"""
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "space.toml"
        p.write_text(text)
        space = sweep.load_space(p)
        t0 = time.perf_counter()
        counts = sweep.run(space, Path(tmp) / "out", progress=False)
        dt = time.perf_counter() - t0
    return {"rows": counts["rows_run"], "points": counts["points"], "seconds": dt,
            "rows_per_minute": counts["rows_run"] / dt * 60, "workers": os.cpu_count(), "frame": "1280x720",
            "row_seconds": counts["row_seconds"]}


def main() -> int:
    res = {"machine": machine(), "cases": [], "scaling": {}, "notes": []}
    say = lambda m: print(f"  .. {m}", file=sys.stderr, flush=True)  # noqa: E731
    say("full-screen pair 1920x1080")
    res["cases"].append({"case": "full-screen pair 1920x1080, Gouraud",
                         **timed(full_screen(1920, 1080, 1), {}, peer=True)})
    for m in NORM_METHODS:
        res["cases"].append({"case": f"full-screen pair 1920x1080, Phong {m}, Blinn, power lut",
                             **timed(full_screen(1920, 1080, 2), {"norm_method": m, "power_method": "lut"},
                                     peer=m == "lut_nr")})
    say("teapot and bunny, and llvmpipe beside each")
    res["cases"].append({"case": "teapot 1920x1080, Gouraud", **timed(scene_prims("teapot", 1920, 1080), {}, peer=True)})
    res["cases"].append({"case": "teapot 1920x1080, Phong lut_nr, power lut",
                         **timed(scene_prims("teapot_phong", 1920, 1080), {"power_method": "lut"}, peer=True)})
    res["cases"].append({"case": "bunny 3840x2160, Gouraud", **timed(scene_prims("bunny", 3840, 2160), {}, peer=True)})
    say("two threads")
    res["threads"] = {"teapot 1920x1080, Gouraud": thread_speedup(scene_prims("teapot", 1920, 1080), {}),
                      "teapot 1920x1080, Phong lut_nr, power lut": thread_speedup(
                          scene_prims("teapot_phong", 1920, 1080), {"power_method": "lut"}),
                      "bunny 3840x2160, Gouraud": thread_speedup(scene_prims("bunny", 3840, 2160), {})}
    say("scaling with pixels")
    sizes = [(1280, 720), (1920, 1080), (3840, 2160)] + ([] if QUICK else [(7680, 4320)])
    px = [timed(full_screen(w, h, 1), {}, reps=3, reference=False) for w, h in sizes]
    res["scaling"]["pixels"] = {"sizes": [f"{w}x{h}" for w, h in sizes], "pixels": [p["pixels_shaded"] for p in px],
                                "model_s": [p["model_s"] for p in px],
                                "exponent": fit_exponent([p["pixels_shaded"] for p in px], [p["model_s"] for p in px])}
    say("scaling with triangles")
    counts = [100, 1000, 10000, 100000] + ([] if QUICK else [1000000])
    tr = [timed(triangle_grid(n, 1920, 1080), {}, reps=3, reference=False) for n in counts]
    res["scaling"]["triangles"] = {"triangles": [t["primitives"] for t in tr], "model_s": [t["model_s"] for t in tr],
                                   "exponent": fit_exponent([t["primitives"] for t in tr], [t["model_s"] for t in tr])}
    say("cost of the counters")
    res["counters"] = {case: counters_cost(case) for case in COMPARED}
    say("the stage units alone")
    res["stages"] = stage_costs()
    say("built for this machine (-march=native)")
    res["native"] = {case: counters_cost(case, "libspanfx_native.so") for case in COMPARED}
    say("baseline build (no per-level versions)")
    res["portable"] = {case: counters_cost(case, "libspanfx_portable.so") for case in COMPARED}
    say("fxpmath peer")
    try:
        res["peer"] = peer_fxpmath(16 if QUICK else 64)
    except ImportError as e:
        res["peer"] = {"error": f"fxpmath not installed: {e}"}
    say("sweep")
    res["sweep"] = sweep_bench(100 if QUICK else 1000)
    out = ROOT / "bench"
    (out / "results.json").write_text(json.dumps(res, indent=1) + "\n")
    md = markdown(res)
    (out / "results.md").write_text(md)
    print(md)
    return 0


def markdown(r: dict) -> str:
    m = r["machine"]
    lines = [f"# spanfx benchmark ({m['git_revision']})", "",
             f"{m['cpu']}, {m['cores']} cores; {m['compiler']}, {m['flags']}; the fitting Gouraud and flat "
             f"rows' span kernel: {m.get('span_kernel', '?')}; the Phong stages' and depth writes' kernels: "
             f"{m.get('stage_kernels', '?')}; Python {m['python']}. One thread, "
             "median of several runs, C calls only.", "",
             "| case | pixels shaded | model Mpix/s (median) | model, best run | reference Mpix/s |",
             "|---|---|---|---|---|"]
    for c in r["cases"]:
        lines.append(f"| {c['case']} | {c['pixels_shaded']:,} | {c['model_mpix_s']:.1f} | "
                     f"{c['model_best_mpix_s']:.1f} | {c.get('reference_mpix_s', float('nan')):.1f} |")
    sp, st = r["scaling"]["pixels"], r["scaling"]["triangles"]
    lines += ["", "## Scaling", "",
              "| pixels | " + " | ".join(sp["sizes"]) + " |", "|---|" + "---|" * len(sp["sizes"]),
              "| model s | " + " | ".join(f"{t:.4f}" for t in sp["model_s"]) + " |", "",
              f"Time against pixel count: exponent {sp['exponent']:.3f}.", "",
              "| triangles (fixed area) | " + " | ".join(f"{n:,}" for n in st["triangles"]) + " |",
              "|---|" + "---|" * len(st["triangles"]),
              "| model s | " + " | ".join(f"{t:.4f}" for t in st["model_s"]) + " |", "",
              f"Time against triangle count at fixed covered area: exponent {st['exponent']:.3f}.", ""]
    pe, te = sp["exponent"], st["exponent"]
    lines += [f"Targets: the pixel exponent within 1.00 +/- 0.1 ({'met' if abs(pe - 1) <= 0.1 else 'not met'}), the "
              f"triangle exponent at most 1 ({'met' if te <= 1 else 'not met'}). At {st['triangles'][-1]:,} triangles "
              f"a triangle costs {st['model_s'][-1] / st['triangles'][-1] * 1e9:.0f} ns (the frame's time over its "
              f"triangles)."]
    spans = [c for c in r["cases"] if c["case"].startswith("teapot") and c.get("spans")]
    lines += [f"{c['case']}: {c['spans']:,} spans of {c['pixels_shaded'] / c['spans']:.1f} pixels on average, "
              f"{c['model_s'] / c['spans'] * 1e9:.0f} ns a span (the frame's time over its spans)." for c in spans]
    lines.append("")
    lines += ["## Counters", "", "Full-screen pair at 1920x1080, the model with its counters and built without them "
              "(`build/libspanfx_nocount.so`, `-DSPANFX_NO_COUNTERS`), calls interleaved within each of several "
              "fresh processes; medians over the processes, and the range of the cost among them:", "",
              "| case | with counters Mpix/s | without Mpix/s | cost (median) | cost, range over processes |",
              "|---|---|---|---|---|"]
    for name, c in r["counters"].items():
        lines.append(f"| {name} | {c['with_mpix_s']:.1f} | {c['without_mpix_s']:.1f} | {c['cost_percent']:+.1f} % | "
                     f"{c['cost_min_percent']:+.1f} to {c['cost_max_percent']:+.1f} % ({c['processes']} processes) |")
    lines.append("")
    if "stages" in r:
        lines += ["The Phong stage units alone (`build/bench_stages`, `bench/stages.c`: a 1920-pixel row of the default "
                  "design in cache, best of several runs), with counters and without:", "",
                  "| unit | with counters ns/pixel | without ns/pixel | cost |", "|---|---|---|---|"]
        lines += [f"| {u} | {c['with_ns']:.3f} | {c['without_ns']:.3f} | "
                  f"{100 * (c['with_ns'] - c['without_ns']) / c['without_ns']:+.1f} % |" for u, c in r["stages"].items()]
        lines.append("")
    builds = {
        "native": ("The same model built with `-O3 -march=native` (`build/libspanfx_native.so`: "
                   "one version of the stage loops, for this processor; the same images, `tests/test_bitexact.py`), "
                   "interleaved with the default build:", "-march=native"),
        "portable": ("The default build against one built with the baseline x86-64 version of the stage loops only "
                     "(`build/libspanfx_portable.so`, `-DSPANFX_PORTABLE`), interleaved: what the vector versions "
                     "picked at load give:", "baseline only"),
    }
    for key, (text, other) in builds.items():
        if key not in r:
            continue
        lines += [text, "", f"| case | default build Mpix/s | {other} Mpix/s |", "|---|---|---|"]
        lines += [f"| {name} | {c['with_mpix_s']:.1f} | {c['without_mpix_s']:.1f} |" for name, c in r[key].items()]
        lines.append("")
    peers = [c for c in r["cases"] if "llvmpipe" in c]
    if peers:
        g0 = next((c["llvmpipe"] for c in peers if "error" not in c["llvmpipe"]), None)
        lines += ["## Against llvmpipe", "",
                  "The same screen-space stream drawn by Mesa llvmpipe (" + (g0["renderer"] if g0 else "unavailable")
                  + ", `LP_NUM_THREADS=1`, float, bench/peer_gl.py: Gouraud interpolates the colour, Phong "
                    "normalises N and evaluates Blinn-Phong with the stream's lights, depth test on), in the same "
                    "run, one thread each. The ratio is llvmpipe's frame time over the model's (counters on, "
                    "bit-exact), the median of rounds in which the two take turns, " + str(PEER_BLOCK) + " frames each "
                    "(the first dropped), llvmpipe kept drawing in a process of its own: the machine's speed drifts "
                    "within a second, and the rounds' range says by how much. The targets are the issue's.", "",
                  "| case | model Mpix/s | llvmpipe Mpix/s | ratio | rounds' range | target | met "
                  "| frames agree (within 2 codes) |",
                  "|---|---|---|---|---|---|---|---|"]
        targets = {"full-screen pair 1920x1080, Gouraud": 2.0,
                   "full-screen pair 1920x1080, Phong lut_nr, Blinn, power lut": 1.5,
                   "teapot 1920x1080, Gouraud": 1.5, "teapot 1920x1080, Phong lut_nr, power lut": 1.5,
                   "bunny 3840x2160, Gouraud": 1.5}
        for c in peers:
            g = c["llvmpipe"]
            t = targets.get(c["case"])
            if "error" in g:
                lines.append(f"| {c['case']} | {c['model_mpix_s']:.1f} | {g['error']} | - | - | {t or '-'} | - | - |")
                continue
            ratio = c["ratio_to_llvmpipe"]
            rr = c.get("ratio_rounds", [ratio])
            lines.append(f"| {c['case']} | {c['model_mpix_s']:.1f} | {g['mpix_s']:.1f} | {ratio:.2f} | "
                         f"{min(rr):.2f} to {max(rr):.2f} ({len(rr)}) | {'>= %.1f' % t if t else '-'} | {'yes' if t and ratio >= t else 'no' if t else '-'} | "
                         f"{100 * g.get('agree_within_2_codes', 0):.2f} % |")
        lines.append("")
    if "threads" in r:
        lines += ["## Threads", "", "One frame on two threads (`spanfx render --threads 2`, spanfx_render_threads: "
                  "bands of rows taken by the threads as they come) against one, in blocks of calls that take turns (each "
                  "block into buffers it has warmed, its first call not counted), medians; the frames, ids and "
                  "counters of the two compared bit for bit:", "",
                  "| case | 1 thread ms | 2 threads ms | speed-up | target | identical |", "|---|---|---|---|---|---|"]
        for name, t in r["threads"].items():
            want = 1.8 if name.startswith("teapot 1920x1080, Gouraud") else None
            lines.append(f"| {name} | {t['one_thread_s'] * 1e3:.2f} | {t['threads_s'] * 1e3:.2f} | "
                         f"{t['speedup']:.2f}x | {'>= %.1fx' % want if want else '-'}"
                         f"{(' (met)' if t['speedup'] >= want else ' (not met)') if want else ''} | "
                         f"{'yes' if t['identical'] else 'NO'} |")
        lines.append("")
    by = {c["case"]: c for c in r["cases"]}
    g, ph = by["full-screen pair 1920x1080, Gouraud"], by["full-screen pair 1920x1080, Phong lut_nr, Blinn, power lut"]
    cost = max(c["cost_percent"] for c in r["counters"].values())
    mp = " Mpix/s"
    rows = [("Gouraud, full screen, counters on", ">= 300 Mpix/s", g["model_mpix_s"], mp, g["model_mpix_s"] >= 300),
            ("Phong lut_nr + Blinn + power lut, full screen", ">= 120 Mpix/s", ph["model_mpix_s"], mp,
             ph["model_mpix_s"] >= 120),
            ("reference, Gouraud", ">= half the model", g["reference_mpix_s"], mp,
             g["reference_mpix_s"] >= 0.5 * g["model_mpix_s"]),
            ("reference, Phong", ">= half the model", ph["reference_mpix_s"], mp,
             ph["reference_mpix_s"] >= 0.5 * ph["model_mpix_s"]),
            ("cost of the counters (the larger of the two)", "< 10 %", cost, " %", cost < 10)]
    lines += ["## Targets", "", "| target | wanted | measured (median) | met |", "|---|---|---|---|"]
    for name, want, got, unit, ok in rows:
        lines.append(f"| {name} | {want} | {got:.1f}{unit} | {'yes' if ok else 'no'} |")
    lines.append("")
    p = r["peer"]
    if "error" in p:
        lines.append(f"Peer: {p['error']}.")
    else:
        lines.append(f"Peer: the same Gouraud spans in fxpmath, vectorised per span: {p['fxpmath_mpix_s']:.3f} "
                     f"Mpix/s; the model {p['model_mpix_s']:.1f} Mpix/s: {p['ratio_model_over_fxpmath']:,.0f}x.")
    s = r["sweep"]
    lines += ["", f"Sweep: {s['rows']} rows ({s['points']} design points x 2 scenes, teapot Gouraud and Phong at "
                  f"{s['frame']}) in {s['seconds']:.1f} s on {s['workers']} worker processes: "
                  f"{s['rows_per_minute']:.0f} rows per minute (target >= 3,000: "
                  f"{'met' if s['rows_per_minute'] >= 3000 else 'not met'}). A row's mean time by stage, in the "
                  "worker (the main process's writing apart): "
                  + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in s.get("row_seconds", {}).items()) + ".", ""]
    lines += [f"Note: {n}." for n in r["notes"]]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--compare":  # one process of counters_cost
        shading, overrides = COMPARED[sys.argv[2]]
        print(json.dumps(compare_builds(full_screen(1920, 1080, shading), overrides, other=sys.argv[3])))
        sys.exit(0)
    sys.exit(main())
