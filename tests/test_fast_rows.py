"""The engine's row loop for a mesh's usual triangle (engine.c fit_rows: Gouraud or flat with
the depth unit, untraced, a triangle whose spans provably neither wrap nor saturate z; colours
that may clamp take its clamping version)
draws what the traced path draws span by span with every check: frames, ids, counters and
per-primitive events, for every compare function and rounding mode, several lanes, a grey
chip, spans clipped at the screen's edges, triangles across bands, colours and depths up to
their limits (where the proof must send a triangle to the checked path), and two threads."""

import platform

import numpy as np
import pytest

from pyharness import design as design_mod
from pyharness import native
from pyharness.geometry import ScreenPrims
from pyharness.render import run_model
from pyharness.stream import quantise

W, H = 160, 150


def soup(seed: int, grey: bool = False, extreme: bool = False, flat_share: float = 0.2, zedge: bool = False) -> ScreenPrims:
    """Overlapping triangles of every size, some reaching past each screen edge."""
    rng = np.random.default_rng(seed)
    P = 260
    centre = rng.uniform([-20, -20], [W + 20, H + 20], (P, 1, 2))
    size = rng.choice([2.0, 6.0, 20.0, 70.0], (P, 1, 1))
    tri = centre + rng.normal(0, 1, (P, 3, 2)) * size
    x, y = tri[:, :, 0].ravel(), tri[:, :, 1].ravel()
    col = rng.uniform(0, 1, (3 * P, 3))
    z = rng.uniform(0.05, 0.95, 3 * P)
    if extreme:
        # colours at 0 and 1 and beyond 1 (clamped by the output quantiser), depths at the ends
        # of their range: the spans that must be checked
        col = np.where(rng.uniform(size=col.shape) < 0.3, np.round(col), col)
        col = np.where(rng.uniform(size=col.shape) < 0.1, 1.3, col)
        z = np.where(rng.uniform(size=z.shape) < 0.2, np.round(z), z)
    if zedge:
        # most vertices at the buffer's far and near codes: with as many accumulator fraction
        # bits as depth bits, the adders' rounding carries z past both, where it saturates
        z = np.where(rng.uniform(size=z.shape) < 0.6, 1 - 1e-12, np.where(rng.uniform(size=z.shape) < 0.5, 0.0, z))
    if grey:
        col = np.repeat(col[:, :1], 3, axis=1)
    flat = col.reshape(P, 3, 3).mean(axis=1)
    shading = np.where(rng.uniform(size=P) < flat_share, 0, 1).astype(np.uint8)
    return ScreenPrims(W, H, np.arange(0, 3 * P + 1, 3), shading, x, y, z, col, flat, np.tile([0, 0, 1.0], (3 * P, 1)))


def render(d: dict, prims: ScreenPrims, traced: bool, threads: int = 1):
    ds = design_mod.to_struct(d)
    s = quantise(d, prims, ds)
    if not traced:
        return run_model(ds, s, W, H, events=True, threads=threads)
    L = native.lib()
    rgb, ids, raw, err = np.empty((H, W, 3), np.uint16), np.empty((H, W), np.int32), native.new_counters(), native.errbuf()
    native.check(L.spanfx_render_traced(ds, s.c_view(), native.ptr(rgb), native.ptr(ids), native.ptr(raw), err,
                                        len(err)), err, "traced")
    return rgb, ids, raw


CASES = [
    ({}, {}),
    ({"depth_func": "lequal"}, {}),
    ({"depth_func": "greater"}, {}),
    ({"depth_func": "gequal"}, {}),
    ({"depth_func": "always"}, {}),
    ({"out_round": "trunc"}, {}),
    ({"pixels_per_clock": 4}, {}),
    ({"pixels_per_clock": 16, "out_round": "trunc", "depth_func": "lequal"}, {}),
    ({}, {"grey": True}),
    ({}, {"extreme": True}),
    ({"out_round": "trunc"}, {"extreme": True}),
    ({"depth_bits": 8}, {"extreme": True}),
    ({"prestep": False}, {}),
    ({"dda_frac_bits": 12}, {"extreme": True}),
    ({"dda_frac_bits": 12, "depth_bits": 12}, {"zedge": True}),
    ({"dda_frac_bits": 12, "depth_bits": 12, "depth_func": "gequal", "out_round": "trunc"}, {"zedge": True}),
    # one bit narrowed off z: half the z values are ties, rounded to the even code
    ({"dda_frac_bits": 12, "depth_bits": 11}, {}),
    ({"dda_frac_bits": 12, "depth_bits": 11, "depth_func": "lequal"}, {"zedge": True}),
]


def cpu_flags() -> set[str]:
    """The processor's flags from /proc/cpuinfo (none where there is no such file)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


AVX512 = {"avx512f", "avx512bw", "avx512vl", "avx512dq", "bmi2"}


@pytest.fixture(params=["span512", "span256", "scalar"])
def kernel(request, monkeypatch):
    """The row loop's spans eight at a time with AVX-512 (rtl_model/span512.h) or AVX2
    (span256.h), and the scalar loop; SPANFX_SPAN512=0 and SPANFX_SPAN256=0 put the kernels
    aside. Where the processor has the instructions the kernel asked for must be the one that
    draws (a processor without AVX-512 draws the span512 case with the next kernel down)."""
    monkeypatch.delenv("SPANFX_SPAN512", raising=False)
    monkeypatch.delenv("SPANFX_SPAN256", raising=False)
    if request.param != "span512":
        monkeypatch.setenv("SPANFX_SPAN512", "0")
    if request.param == "scalar":
        monkeypatch.setenv("SPANFX_SPAN256", "0")
    flags = cpu_flags() if platform.machine() == "x86_64" else set()
    want = {"span512": 2 if AVX512 <= flags else 1 if "avx2" in flags else 0,
            "span256": 1 if "avx2" in flags else 0, "scalar": 0}[request.param]
    got = native.lib().spanfx_span_kernel()
    assert got == want, f"{request.param}: kernel {got}, the processor has {sorted((AVX512 | {'avx2'}) & flags)}"
    return request.param


@pytest.mark.parametrize("over,kind", CASES, ids=[f"{o}-{k}" for o, k in CASES])
def test_the_row_loop_draws_what_the_checked_path_draws(over, kind, kernel):
    d = design_mod.resolve({"depth_test": "on", **over}, {"width": W, "height": H})
    for seed in range(3):
        prims = soup(seed, **kind)
        a = render(d, prims, traced=False)
        b = render(d, prims, traced=True)
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]), f"seed {seed}: frames differ"
        assert np.array_equal(a[2], b[2]), f"seed {seed}: counters differ"
        c = render(d, prims, traced=False, threads=2)
        assert all(np.array_equal(a[k], c[k]) for k in range(4)), f"seed {seed}: two threads differ"
        cnt = native.counters_to_dict(a[2])
        assert cnt["pixels_shaded"] > 5000, "the soup must draw"
        assert cnt["depth_failed"] > 100 or d["depth_func"] == "always", "the soup must overlap"


def test_clamps_are_counted_as_the_checked_path_counts_them(kernel):
    """Colours beyond 1 clamp at the quantiser (the clamping row loop takes such triangles),
    depths at the ends saturate (those take the checked path): the row loops count what the
    traced path counts."""
    d = design_mod.resolve({"depth_test": "on"}, {"width": W, "height": H})
    prims = soup(7, extreme=True)
    a = render(d, prims, traced=False)
    b = render(d, prims, traced=True)
    cnt = native.counters_to_dict(a[2])
    assert np.array_equal(a[2], b[2])
    assert cnt["sat"]["output"] > 100
    d = design_mod.resolve({"depth_test": "on", "dda_frac_bits": 12, "depth_bits": 12}, {"width": W, "height": H})
    a = render(d, soup(3, zedge=True), traced=False)
    assert native.counters_to_dict(a[2])["sat"]["depth"] > 0, "the soup must saturate z"


PHONG_CASES = [{}, {"depth_func": "lequal"}, {"pixels_per_clock": 4, "norm_pipelined": False},
               {"depth_test": "off"}, {"depth_bits": 8}]


@pytest.mark.parametrize("over", PHONG_CASES, ids=[str(o) for o in PHONG_CASES])
def test_the_phong_row_loop_fills_the_blocks_the_checked_path_fills(over):
    """fit_rows_phong: a Phong mesh's rows straight into the fragment blocks, against the traced
    path's spans; with the depth unit and without, where the loop writes the ids itself."""
    from pyharness.geometry import guard_band, screen_primitives
    from pyharness.render import resolve_design
    from pyharness.scene import load_scene

    scene = load_scene("teapot_phong")
    d = resolve_design(scene, {"depth_test": "on", "power_method": "lut", **over}, 200, 150)
    ds = design_mod.to_struct(d)
    s = quantise(d, screen_primitives(scene, 200, 150, guard_band(d)), ds)
    a = run_model(ds, s, 200, 150, events=True)
    c = run_model(ds, s, 200, 150, events=True, threads=2)
    L = native.lib()
    rgb, ids, raw, err = np.empty((150, 200, 3), np.uint16), np.empty((150, 200), np.int32), native.new_counters(), native.errbuf()
    native.check(L.spanfx_render_traced(ds, s.c_view(), native.ptr(rgb), native.ptr(ids), native.ptr(raw), err,
                                        len(err)), err, "traced")
    assert np.array_equal(a[0], rgb) and np.array_equal(a[1], ids)
    assert np.array_equal(a[2], raw), "counters differ"
    assert all(np.array_equal(a[k], c[k]) for k in range(4))
    assert native.counters_to_dict(a[2])["pixels_shaded"] > 3000


def test_the_stage_kernels_are_those_the_processor_and_environment_allow(monkeypatch):
    """spanfx_stage_kernels (bench's header): the normaliser, shader and depth write kernels of the
    default design wherever the processor has AVX2, each put aside by its environment switch.
    Their frames are checked against the block loops in tests/c/test_blocks.c and test_depth.c,
    and against the builds without them in tests/test_bitexact.py."""
    flags = cpu_flags() if platform.machine() == "x86_64" else set()
    for var in ("SPANFX_NORM256", "SPANFX_SHADE256", "SPANFX_DEPTH256"):
        monkeypatch.delenv(var, raising=False)
    L = native.lib()
    assert L.spanfx_stage_kernels() == (7 if "avx2" in flags else 0)
    for bit, var in ((1, "SPANFX_NORM256"), (2, "SPANFX_SHADE256"), (4, "SPANFX_DEPTH256")):
        monkeypatch.setenv(var, "0")
        assert L.spanfx_stage_kernels() == (7 & ~bit if "avx2" in flags else 0), var
        monkeypatch.delenv(var)
