"""The RTL of every datapath unit (rtl_model/verilog/) against the golden vectors, under Icarus
Verilog and cocotb (pyharness/rtl.py): every unit on every committed set, the end-to-end pipeline
reproducing pixels.hex; every method and mode the committed sets do not reach, on sets written
here; and the checks fail where they must: an altered record, an altered RTL rounding, and
vectors from a C model with an altered rounding against the unchanged RTL."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pyharness import rtl, vectors
from test_fast_rows import cpu_flags

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = rtl.golden_dirs()
ALL_UNITS = list(rtl.UNITS)


def run(vec: Path, unit: str, tmp: Path, dut: Path | None = None):
    vs = rtl.VectorSet(vec)
    return [rtl.run_job(j, vs, dut, build_root=tmp) for j in rtl.jobs_for(vs, unit)]


@pytest.mark.parametrize("vec", GOLDEN, ids=[p.name for p in GOLDEN])
def test_every_unit_passes_on_every_golden_set(vec, tmp_path):
    done = []
    for unit in ALL_UNITS:
        for r in run(vec, unit, tmp_path):
            assert r.passed, f"{vec.name} {r.job.unit}: {r.message}"
            assert r.items > 0
            done.append(r.job.unit)
    # the pipeline end to end (but for a chip with the perspective divider, which has no RTL: its
    # units after the divider run on the divider's outputs), and every unit the set's chip has
    design = json.loads((vec / "manifest.json").read_text())["design"]
    persp = design["interp"] == "perspective"
    assert ("pixels" in done) != persp
    # the divider's RTL is the exact method's (subdivide's exact points among them)
    assert ("persp_unit" in done) == (persp and design["persp_method"] != "recip")
    assert "span_dda" in done and ("quant_gouraud" in done or "quant_phong" in done)


# sets for what the committed ones do not reach: the normaliser and power methods they lack,
# a grey chip, several lanes, every depth compare, Gouraud beside Phong in one stream
EXTRA = {
    "norm_none": ("highlight", {"norm_method": "none"}, ["normalise", "pixels"]),
    "norm_taylor1": ("highlight", {"norm_method": "taylor1", "norm_round": "trunc"}, ["normalise", "pixels"]),
    "norm_lut": ("highlight", {"norm_method": "lut", "norm_lut_bits": 5, "norm_round": "half_up"},
                 ["normalise", "pixels"]),
    "norm_exact_wide": ("highlight", {"norm_method": "exact", "unit_frac_bits": 16, "normal_frac_bits": 14},
                        ["normalise", "shader", "pixels"]),
    "power_lut": ("highlight", {"power_method": "lut", "power_lut_bits": 6}, ["power", "shader", "pixels"]),
    "power_schlick": ("highlight", {"power_method": "schlick", "shade_round": "trunc"}, ["power", "shader", "pixels"]),
    "power_squaring_16": ("highlight", {"power_method": "squaring", "power_frac_bits": 16}, ["power", "shader"]),
    "lanes_4": ("quad", {"pixels_per_clock": 4}, ["span_dda"]),
    "grey_trunc": ("quad", {"out_round": "trunc", "out_bits": 10}, ["quant", "pixels"]),
    "depth_greater": ("two_spheres", {"depth_func": "greater", "depth_bits": 16}, ["depth", "pixels"]),
    "depth_lequal": ("overlap", {"depth_func": "lequal"}, ["depth", "pixels"]),
    "recip_nr_3": ("sphere", {"recip_method": "nr", "recip_iterations": 3, "recip_seed_bits": 4}, ["recip"]),
}


@pytest.mark.parametrize("name", list(EXTRA))
def test_methods_beyond_the_golden_sets(name, tmp_path):
    scene, design, units = EXTRA[name]
    out = tmp_path / name
    vectors.write(scene, design, out, 40, 32)
    for unit in units:
        res = run(out, unit, tmp_path / "b")
        assert res, f"{name}: no {unit} job"
        for r in res:
            assert r.passed, f"{name} {r.job.unit}: {r.message}"


def test_depth_funcs_cover_every_compare():
    funcs = {EXTRA[n][1].get("depth_func") for n in EXTRA} | {json.loads(
        (v / "manifest.json").read_text())["design"]["depth_func"] for v in GOLDEN}
    assert {"less", "lequal", "greater"} <= funcs


def altered_copy(src: Path, dst: Path, file: str, record: int) -> None:
    """dst: a copy of vector set src with one record of `file` changed in its lowest field, the
    manifest's digest updated (so only the content is wrong)."""
    import hashlib

    shutil.copytree(src, dst)
    lines = (dst / file).read_text().split("\n")
    v = int(lines[record], 16) ^ 1
    lines[record] = f"{v:0{len(lines[record])}x}"
    data = "\n".join(lines).encode()
    (dst / file).write_bytes(data)
    man = json.loads((dst / "manifest.json").read_text())
    man["files"][file]["sha256"] = hashlib.sha256(data).hexdigest()
    (dst / "manifest.json").write_text(json.dumps(man))


def test_an_altered_record_fails_naming_it(tmp_path):
    src = ROOT / "vectors" / "sphere_gouraud"
    altered_copy(src, tmp_path / "v", "pixels.hex", 17)
    res = run(tmp_path / "v", "pixels", tmp_path / "b")
    assert len(res) == 1 and not res[0].passed
    assert "MISMATCH pixels.hex record 17 (line 18)" in res[0].message and "field b" in res[0].message


def test_an_altered_rtl_rounding_fails(tmp_path):
    # the quantiser's half-up rounding made a truncation: swapped in as a user's module would be
    text = (rtl.VERILOG / "spanfx_quant.v").read_text()
    assert "ROUND == 1 ? q_up" in text
    mine = tmp_path / "my_quant.v"
    mine.write_text(text.replace("ROUND == 1 ? q_up", "ROUND == 1 ? q_floor"))
    res = run(ROOT / "vectors" / "sphere_gouraud", "quant", tmp_path / "b", dut=mine)
    assert res and not res[0].passed and "MISMATCH pixels.hex" in res[0].message and "field code" in res[0].message
    # and the unchanged module, given the same way, passes
    ok = tmp_path / "same_quant.v"
    ok.write_text(text)
    assert all(r.passed for r in run(ROOT / "vectors" / "sphere_gouraud", "quant", tmp_path / "c", dut=ok))


# the C normaliser's rounding of N' made a truncation whatever norm_round says, in the block
# loops (drawn with the AVX2 kernel put aside) or in the kernel (rtl_model/norm256.h, which draws
# the scene's clean blocks where the processor has AVX2, scaling the scene's formats in doubles)
ALTERED_C_ROUNDINGS = {
    "loops": ("normalise.c", "bias[p] = fx_round_bias(sh[p], rnd);", "bias[p] = 0;", {"SPANFX_NORM256": "0"}),
    "kernel": ("norm256.h", "norm256_round_pd(__m256d x, fx_round rnd)\n{\n",
               "norm256_round_pd(__m256d x, fx_round rnd)\n{\n    if (1) return _mm256_floor_pd(x);\n", {}),
}


@pytest.mark.parametrize("where", sorted(ALTERED_C_ROUNDINGS))
def test_vectors_of_an_altered_c_rounding_fail_against_the_rtl(tmp_path, where):
    # built apart; its vectors differ from the RTL's reading of the contract
    name, old, new, extra_env = ALTERED_C_ROUNDINGS[where]
    src = tmp_path / "src"
    shutil.copytree(ROOT / "rtl_model", src / "rtl_model")
    shutil.copytree(ROOT / "csrc", src / "csrc")
    norm = src / "rtl_model" / name
    text = norm.read_text()
    assert text.count(old) == 1
    norm.write_text(text.replace(old, new))
    lib = tmp_path / "libspanfx.so"
    files = sorted(str(p) for p in (src / "rtl_model").glob("*.c")) + sorted(str(p) for p in (src / "csrc").glob("*.c"))
    subprocess.run(["cc", "-std=c11", "-O1", "-fPIC", "-shared", "-o", str(lib), *files, "-lm", "-pthread"], check=True)
    out = tmp_path / "vec"
    env = dict(os.environ, SPANFX_LIB=str(lib), **extra_env)
    r = subprocess.run([sys.executable, "-m", "pyharness", "vectors", "highlight", "--out", str(out), "--width", "32",
                        "--height", "32"], cwd=ROOT, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    res = run(out, "normalise", tmp_path / "b")
    mismatched = any(not x.passed and "MISMATCH" in x.message for x in res)
    # a processor without AVX2 never runs the kernel: its altered copy changes nothing there
    assert mismatched == (where == "loops" or "avx2" in cpu_flags())


def test_the_cli_takes_a_users_set_and_refuses_a_bad_one(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pyharness.rtl", "test", "--vec", str(ROOT / "vectors" / "quad_polygon"),
                        "--unit", "span_dda"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "1 of 1 unit runs pass" in r.stdout, r.stdout + r.stderr
    r = subprocess.run([sys.executable, "-m", "pyharness.rtl", "test", "--vec", str(tmp_path)], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 2 and "no manifest" in r.stderr
    r = subprocess.run([sys.executable, "-m", "pyharness.rtl", "params", str(ROOT / "vectors" / "sphere_gouraud"),
                        "quant"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "-Pspanfx_quant.F=24" in r.stdout and "-Pspanfx_quant.N=8" in r.stdout


def c_table(design: dict, which: int, n: int = 1) -> list[int]:
    import numpy as np

    from pyharness import design as design_mod
    from pyharness import native

    L = native.lib()
    out = np.zeros(8192, np.int64)
    err = native.errbuf()
    k = L.spanfx_unit_table(design_mod.to_struct(design), which, n, native.ptr(out), out.size, err, len(err))
    assert k >= 0, err.value
    return out[:k].tolist()


@pytest.mark.parametrize("over", [{"norm_method": "lut", "norm_lut_bits": 4, "norm_frac_bits": 10},
                                  {"norm_method": "lut_lerp", "norm_lut_bits": 8, "norm_frac_bits": 20},
                                  {"norm_method": "lut_nr", "norm_lut_bits": 12, "norm_frac_bits": 24}])
def test_rtl_normaliser_tables_equal_the_models(over):
    from pyharness import design as design_mod

    d = design_mod.resolve(over)
    assert rtl.norm_table(d) == c_table(d, 0) and len(rtl.norm_table(d)) > 10


@pytest.mark.parametrize("n", [1, 2, 7, 40, 200, 2048])
def test_rtl_power_tables_equal_the_models(n):
    from pyharness import design as design_mod

    for over in ({"power_method": "lut", "power_lut_bits": 6, "power_frac_bits": 12},
                 {"power_method": "lut_lerp", "power_lut_bits": 11, "power_frac_bits": 16}):
        d = design_mod.resolve(over)
        assert rtl.power_table(d, n) == c_table(d, 1, n)


def test_rtl_recip_rom_is_the_models():
    # the RTL computes its seed ROM from recip.h's formula at elaboration; the unit-level vectors
    # check it entry by entry through every seed index (every area below 2^10), and this checks
    # the formula's reading here against the model's table
    from pyharness import design as design_mod

    for k in (2, 6, 10):
        d = design_mod.resolve({"recip_method": "nr", "recip_seed_bits": k, "recip_frac_bits": 20})
        rf = 20
        want = [(2 * (1 << (rf + k + 1)) + (1 << (k + 1)) + 2 * i + 1) // (2 * ((1 << (k + 1)) + 2 * i + 1))
                for i in range(1 << k)]
        assert c_table(d, 2) == want


@pytest.mark.parametrize("vec", GOLDEN, ids=[p.name for p in GOLDEN])
def test_measured_cycles_are_the_cycle_models(vec, tmp_path):
    # each unit's latency and interval in the RTL, without gaps or back-pressure, against
    # spanfx_unit_timing (rtl_model/cycles.h); the pipeline's latency against the frame's fill
    vs = rtl.VectorSet(vec)
    rows = rtl.timing(vs, build_root=tmp_path)
    # the whole pipeline's fill where its RTL is the chip's (not with the perspective divider)
    whole = {"pixels"} if vs.design["interp"] == "affine" else set()
    assert {r["unit"] for r in rows} >= {"recip"} | whole or vs.design["norm_pipelined"] is False
    for r in rows:
        assert r["passed"], r
        assert r["rtl_latency"] == r["model_latency"], r
        if r["unit"] != "pixels":  # with a depth unit the writes are fewer than the fragments
            assert r["rtl_interval"] == pytest.approx(r["model_interval"]), r


def test_a_grey_phong_chip_shades_one_channel(tmp_path):
    # a grey material under a white light: the chip computes one colour channel (COLS = 1) and
    # drives it onto all three; the RTL shader and the whole pipeline still match the vectors
    text = (ROOT / "pyharness" / "scenes" / "highlight.toml").read_text()
    text = text.replace("ambient = [0.1, 0.5, 0.2]", "ambient = [0.3, 0.3, 0.3]").replace(
        "diffuse = [0.15, 0.6, 0.25]", "diffuse = [0.5, 0.5, 0.5]")
    scene = tmp_path / "grey_highlight.toml"
    scene.write_text(text)
    out = tmp_path / "grey"
    vectors.write(str(scene), {}, out, 40, 32)
    vs = rtl.VectorSet(out)
    assert vs.chip["color_channels"] == 1
    for unit in ("shader", "pixels"):
        res = run(out, unit, tmp_path / "b")
        assert res
        for r in res:
            if unit == "shader":
                assert r.job.parameters["COLS"] == 1
            assert r.passed, f"grey {r.job.unit}: {r.message}"


def test_the_perspective_divider_keeps_its_latency_and_rate(tmp_path):
    # a pixel a clock, di + f + 2 clocks from operands to quotient (rtl_model/persp.h), as the
    # cycle model has it (spanfx_persp's pipeline depth)
    from pyharness import design as design_mod
    from pyharness.units import persp_span

    vs = rtl.VectorSet(ROOT / "vectors" / "floor_persp_exact")
    job = next(j for j in rtl.jobs_for(vs, "persp") if j.unit == "persp_unit")
    r = rtl.runner_for("icarus")(job, vs, build_root=tmp_path, timing=True)
    assert r.passed, r.message
    d = design_mod.resolve(vs.design)
    latency = persp_span(d, np.zeros(1), np.ones(1), 1.0, 0.5, 4)[3]
    assert r.latency == latency == d["dda_int_bits"] + d["dda_frac_bits"] + 2
    assert r.interval == pytest.approx(1.0)
