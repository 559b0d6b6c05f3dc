"""Golden vectors: the committed set regenerates byte for byte, spanfx-sim replays every set,
and every kind of damage is caught with the documented exit status."""

import hashlib
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from pyharness import design as design_mod
from pyharness import vectors

ROOT = Path(__file__).resolve().parent.parent
SIM = ROOT / "build" / "spanfx-sim"
SETS = sorted(p.parent for p in (ROOT / "vectors").glob("*/manifest.json"))


def sim(d: Path):
    return subprocess.run([str(SIM), str(d)], capture_output=True, text=True)


def test_golden_list_covers_the_required_cases():
    sets = vectors.golden_list()
    assert len(sets) >= 6
    assert {s["name"] for s in sets} == {p.name for p in SETS}
    designs = [s.get("design", {}) for s in sets]
    norm_methods = {d.get("norm_method", "lut_nr") for d, s in zip(designs, sets)
                    if s["scene"] in ("highlight", "point_light", "teapot_phong")}
    assert len(norm_methods) >= 3
    scenes = {s["scene"] for s in sets}
    assert {"sphere_flat", "sphere", "quad"} <= scenes
    assert sum(f.stat().st_size for d in SETS for f in d.iterdir()) < 6_000_000


def test_golden_set_regenerates_byte_identical(tmp_path):
    vectors.write_golden(tmp_path)
    for d in SETS:
        new = tmp_path / d.name
        # the completion record (outset.py) carries the time it was written: not committed
        assert (new / ".spanfx-output.json").is_file()
        assert sorted(p.name for p in new.iterdir() if p.name != ".spanfx-output.json") == \
            sorted(p.name for p in d.iterdir() if p.name != ".spanfx-output.json"), d.name
        for f in d.iterdir():
            if f.name == ".spanfx-output.json":
                continue
            assert (new / f.name).read_bytes() == f.read_bytes(), f"{d.name}/{f.name} differs from a fresh run"


@pytest.mark.parametrize("d", SETS, ids=[d.name for d in SETS])
def test_spanfx_sim_replays_golden_set(d):
    r = sim(d)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "all match" in r.stdout


def test_manifest_describes_every_file():
    d = SETS[0]
    m = json.loads((d / "manifest.json").read_text())
    assert m["format_version"] == 2 and m["seed"] == 1 and m["generator"].startswith("spanfx ")
    for name, f in m["files"].items():
        data = (d / name).read_bytes()
        assert f["records"] == data.count(b"\n")
        assert f["sha256"] == hashlib.sha256(data).hexdigest()
        assert sum(x["bits"] for x in f["fields"]) == f["record_bits"]
        assert f["hex_digits"] == (f["record_bits"] + 3) // 4
        assert all(len(line) == f["hex_digits"] for line in data.decode().splitlines())


@pytest.fixture
def damaged(tmp_path):
    src = next(d for d in SETS if d.name.startswith("highlight"))
    dst = tmp_path / src.name
    shutil.copytree(src, dst)
    return dst


def rewrite(d: Path, name: str, text: str, fix_sha=True, fix_count=False):
    (d / name).write_text(text)
    m = json.loads((d / "manifest.json").read_text())
    if fix_sha:
        m["files"][name]["sha256"] = hashlib.sha256(text.encode()).hexdigest()
    if fix_count:
        m["files"][name]["records"] = text.count("\n")
    (d / "manifest.json").write_text(json.dumps(m))


def flip_last_digit(line: str) -> str:
    return line[:-1] + ("1" if line[-1] == "0" else "0")


@pytest.mark.parametrize("name", ["setup_attr_out.hex", "span_dda.hex", "normalise_out.hex", "shader_out.hex",
                                  "pixels.hex", "unit_recip.hex", "unit_power.hex"])
def test_altered_record_is_a_mismatch(damaged, name):
    lines = (damaged / name).read_text().splitlines()
    k = len(lines) // 2
    lines[k] = flip_last_digit(lines[k])
    rewrite(damaged, name, "\n".join(lines) + "\n")
    r = sim(damaged)
    assert r.returncode == 1, r.stdout + r.stderr
    assert f"MISMATCH {name}" in r.stdout and f"record {k} " in r.stdout and "expected 0x" in r.stdout


def test_missing_record_is_a_mismatch(damaged):
    lines = (damaged / "edge_walk.hex").read_text().splitlines()
    rewrite(damaged, "edge_walk.hex", "\n".join(lines[:-1]) + "\n", fix_count=True)
    r = sim(damaged)
    assert r.returncode == 1 and "records expected" in r.stdout


def test_altered_stimulus_changes_the_responses(damaged):
    lines = (damaged / "setup_in.hex").read_text().splitlines()
    lines[-1] = flip_last_digit(lines[-1])  # the last vertex's y moves by one subpixel
    rewrite(damaged, "setup_in.hex", "\n".join(lines) + "\n")
    r = sim(damaged)
    assert r.returncode == 1, r.stdout + r.stderr


@pytest.mark.parametrize("how", ["sha", "truncated", "malformed", "missing", "manifest_json", "unknown_field",
                                 "layout"])
def test_damaged_files_are_errors(damaged, how):
    name = "span_dda.hex"
    text = (damaged / name).read_text()
    if how == "sha":
        (damaged / name).write_text(flip_last_digit(text.rstrip("\n")) + "\n")
    elif how == "truncated":
        rewrite(damaged, name, text[: len(text) // 2])
    elif how == "malformed":
        rewrite(damaged, name, "zz" + text[2:])
    elif how == "missing":
        (damaged / name).unlink()
    elif how == "manifest_json":
        (damaged / "manifest.json").write_text((damaged / "manifest.json").read_text()[:-20])
    elif how == "unknown_field":
        m = json.loads((damaged / "manifest.json").read_text())
        m["design"]["bogus_bits"] = 3
        (damaged / "manifest.json").write_text(json.dumps(m))
    elif how == "layout":
        m = json.loads((damaged / "manifest.json").read_text())
        m["files"][name]["fields"][0]["bits"] += 1
        (damaged / "manifest.json").write_text(json.dumps(m))
    r = sim(damaged)
    assert r.returncode == 2, (how, r.stdout, r.stderr)
    assert r.stderr.startswith("spanfx-sim: ")


def test_help():
    r = subprocess.run([str(SIM), "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "usage: spanfx-sim" in r.stdout and "example:" in r.stdout
    r = subprocess.run([str(SIM)], capture_output=True, text=True)
    assert r.returncode == 2


def test_directory_appears_atomically(tmp_path, monkeypatch):
    out = tmp_path / "vec"
    vectors.write("quad", {}, out, 16, 16)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def broken(design):
        raise RuntimeError("killed mid-way")

    monkeypatch.setattr(vectors, "layouts", broken)
    with pytest.raises(RuntimeError):
        vectors.write("quad", {"out_round": "trunc"}, out, 16, 16)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # the old set, whole
    assert [p.name for p in tmp_path.iterdir()] == ["vec"]  # no temporary directory left
    with pytest.raises(RuntimeError):
        vectors.write("quad", {}, tmp_path / "fresh", 16, 16)
    assert not (tmp_path / "fresh").exists()


def test_cli_writes_a_replayable_set(tmp_path):
    import sys

    d = tmp_path / "d.toml"
    d.write_text('norm_method = "lut"\npower_method = "schlick"\n')
    r = subprocess.run([sys.executable, "-m", "pyharness", "vectors", "highlight", "--design", str(d), "--out",
                        str(tmp_path / "v"), "--width", "32", "--height", "32", "--level", "2"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "v" / "manifest.json").read_text())
    assert m["design"]["power_method"] == "schlick" and m["level"] == 2
    assert m["files"]["unit_power.hex"]["records"] == 4097  # every 12-bit input of the scene's exponent
    assert sim(tmp_path / "v").returncode == 0


def test_docs_tables_match_the_default_layouts():
    # docs/vectors.md gives every file's fields at the default design (1280x720)
    import re

    doc = (Path(__file__).resolve().parent.parent / "docs" / "vectors.md").read_text()
    for lay in vectors.layouts(design_mod.default()):
        sec = re.search(r"### `%s`.*?Record: (\d+) bits" % re.escape(lay["file"]), doc, re.S)
        assert sec, lay["file"]
        rows = re.findall(r"^\| `(\w+)` \| (\d+) \| (yes|no) \| ([^|]+) \|$", sec.group(0), re.M)
        want = [(f["name"], str(f["bits"]), "yes" if f["signed"] else "no", f["q"]) for f in lay["fields"]]
        assert [(a, b, c, d.strip()) for a, b, c, d in rows] == want, lay["file"]
        assert int(sec.group(1)) == lay["record_bits"], lay["file"]


def test_depth_vectors_carry_the_depth_unit(tmp_path):
    d = ROOT / "vectors" / "two_spheres_depth"
    m = json.loads((d / "manifest.json").read_text())
    assert m["chip"] == {"color_channels": 3, "depth": True} and m["design"]["depth_test"] == "auto"
    assert m["design"]["depth_func"] == "greater"
    lay = m["files"]["depth.hex"]
    names = [f["name"] for f in lay["fields"]]
    assert names == ["prim", "row", "x", "z", "old", "pass"]
    recs = []
    for line in (d / "depth.hex").read_text().splitlines():
        v, out = int(line, 16), {}
        for f in reversed(lay["fields"]):
            out[f["name"]] = v & ((1 << f["bits"]) - 1)
            v >>= f["bits"]
        recs.append(out)
    passed = sum(r["pass"] for r in recs)
    # drawn back to front under "greater", the nearer sphere fails where they overlap; only the
    # passing fragments are written
    assert 0 < passed < len(recs)
    assert passed == m["files"]["pixels.hex"]["records"]
    # the channel after the colours carries z (uQ0.depth_bits codes), wider than a colour code
    attr = m["files"]["setup_attr_in.hex"]
    assert max(f["bits"] for f in attr["fields"]) >= 21
    # a manifest that names another chip is refused: z would be read as a fourth colour channel
    bad = tmp_path / "v"
    shutil.copytree(d, bad)
    m["chip"]["depth"] = False
    (bad / "manifest.json").write_text(json.dumps(m))
    r = sim(bad)
    assert r.returncode == 2 and "this chip has 3 colour channels" in r.stderr, r.stderr
    # an altered depth decision is a mismatch of the depth unit
    shutil.rmtree(bad)
    shutil.copytree(d, bad)
    lines = (bad / "depth.hex").read_text().splitlines()
    k = len(lines) // 2
    lines[k] = flip_last_digit(lines[k])
    rewrite(bad, "depth.hex", "\n".join(lines) + "\n")
    r = sim(bad)
    assert r.returncode == 1 and "MISMATCH depth.hex (unit depth)" in r.stdout, r.stdout + r.stderr


def test_teapot_vectors_with_the_default_design(tmp_path):
    # the teapot overlaps itself: the default chip has a depth unit, and its vectors replay
    m = vectors.write("teapot", {}, tmp_path / "v", 24, 24)
    assert m["chip"]["depth"] is True and m["files"]["depth.hex"]["records"] > 0
    r = sim(tmp_path / "v")
    assert r.returncode == 0, r.stdout + r.stderr
