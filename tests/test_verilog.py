"""The golden span DDA vectors drive an RTL implementation: rtl_model/verilog/span_dda.v under
Icarus Verilog (iverilog, vvp from PATH), checked bit for bit by rtl_model/verilog/tb_span_dda.v.

A synthetic vector set, written here in the vector file format, proves the testbench and the
format reader; then every committed set under vectors/ with span DDA files must pass, and an
altered copy must fail naming the altered record.
"""

import hashlib
import json
import random
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
VERILOG = ROOT / "rtl_model" / "verilog"
SOURCES = [VERILOG / "tb_span_dda.v", VERILOG / "span_dda.v"]
IN_FILE, OUT_FILE = "span_dda_in.hex", "span_dda.hex"

IN_FIELDS = ["prim", "row", "x0", "count", "ch", "w", "start", "step"]
OUT_FIELDS = ["prim", "row", "x", "ch", "value"]


# ---------------------------------------------------------------------------------------------
# The vector file format

def _check_fields(fields, names, file_name):
    got = [f["name"] for f in fields]
    assert got == names, f"{file_name}: fields {got}, the testbench reads {names}"


def field_offsets(fields):
    """{name: (lsb, bits, signed)}: fields are most significant first, so offsets count from the
    end of the list."""
    out, lsb = {}, 0
    for f in reversed(fields):
        out[f["name"]] = (lsb, int(f["bits"]), bool(f.get("signed", False)))
        lsb += int(f["bits"])
    return out


def encode(fields, values):
    """One record as an int: each field two's complement at its width."""
    rec = 0
    for f in fields:
        bits = int(f["bits"])
        v = values[f["name"]]
        lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if f.get("signed") else (0, (1 << bits) - 1)
        assert lo <= v <= hi, f"{f['name']} = {v} does not fit {bits} bits"
        rec = (rec << bits) | (v & ((1 << bits) - 1))
    return rec


def decode(fields, rec):
    out = {}
    for name, (lsb, bits, signed) in field_offsets(fields).items():
        v = (rec >> lsb) & ((1 << bits) - 1)
        if signed and v >> (bits - 1):
            v -= 1 << bits
        out[name] = v
    return out


def sign_extend(v, w):
    v &= (1 << w) - 1
    return v - (1 << w) if v >> (w - 1) else v


def write_hex(path, fields, records):
    """Writes records (ints) in the format; returns the manifest entry for the file."""
    record_bits = sum(int(f["bits"]) for f in fields)
    digits = (record_bits + 3) // 4
    text = "".join(f"{r:0{digits}x}\n" for r in records)
    data = text.encode("ascii")
    Path(path).write_bytes(data)
    return {
        "records": len(records),
        "record_bits": record_bits,
        "hex_digits": digits,
        "sha256": hashlib.sha256(data).hexdigest(),
        "fields": fields,
    }


def read_hex(path, entry):
    lines = Path(path).read_text(encoding="ascii").split("\n")
    assert lines[-1] == "", f"{path}: last line not ended by \\n"
    return [int(line, 16) for line in lines[:-1]]


def dda_fields(wmax):
    u = lambda name, bits: {"name": name, "bits": bits, "signed": False}  # noqa: E731
    s = lambda name: {"name": name, "bits": wmax, "signed": True}  # noqa: E731
    fin = [u("prim", 24), u("row", 16), u("x0", 16), u("count", 16), u("ch", 8), u("w", 8),
           s("start"), s("step")]
    fout = [u("prim", 24), u("row", 16), u("x", 16), u("ch", 8), s("value")]
    return fin, fout


def write_vector_set(directory, wmax, spans):
    """spans: list of input-record dicts (prim row x0 count ch w start step, start and step
    already sign-extended from w). Writes both files and manifest.json, the expected values
    computed from the closed form (start + k step) mod 2^w."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    fin, fout = dda_fields(wmax)
    recs_in, recs_out = [], []
    for s in spans:
        recs_in.append(encode(fin, s))
        for k in range(s["count"]):
            value = sign_extend(s["start"] + k * s["step"], s["w"])
            recs_out.append(encode(fout, {"prim": s["prim"], "row": s["row"], "x": s["x0"] + k,
                                          "ch": s["ch"], "value": value}))
    manifest = {
        "format_version": 1,
        "files": {
            IN_FILE: write_hex(directory / IN_FILE, fin, recs_in),
            OUT_FILE: write_hex(directory / OUT_FILE, fout, recs_out),
        },
    }
    (directory / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def random_spans(rng, wmax, n_spans, wmin=8, wtop=40):
    """Spans of 1..4 channels each; one record per (span, channel), engine order. Widths
    wmin..min(wtop, wmax); starts anywhere in the register, steps small or anywhere (so that many
    spans wrap), plus the corner cases first."""
    wtop = min(wtop, wmax)
    spans = []

    def add(prim, row, x0, count, chans):
        for ch, (w, start, step) in enumerate(chans):
            spans.append({"prim": prim, "row": row, "x0": x0, "count": count, "ch": ch, "w": w,
                          "start": sign_extend(start, w), "step": sign_extend(step, w)})

    lo, hi = -(1 << (wtop - 1)), (1 << (wtop - 1)) - 1
    add(0, 0, 0, 1, [(wtop, lo, -1)])                              # one pixel
    add(0, 0, 1, 300, [(wtop, hi - 5, 1), (wtop, lo + 3, -1)])     # wrap both ways
    add(1, 2, 65535 - 299, 300, [(8, 127, 127), (8, -128, -128), (8, 5, 0)])  # x up to 65535
    add(2, 3, 17, 256, [(wtop, lo, lo), (9, 0, (1 << 8) - 1)])     # step = most negative
    while len(spans) < n_spans:
        count = rng.randint(1, 300)
        chans = []
        for _ in range(rng.randint(1, 4)):
            w = rng.randint(wmin, wtop)
            start = rng.randrange(1 << w)
            if rng.random() < 0.5:
                step = rng.randrange(1 << w)
            else:
                step = rng.randint(-(1 << (w // 2)), 1 << (w // 2))
            chans.append((w, start, step))
        add(rng.randrange(1 << 24), rng.randrange(1 << 16), rng.randint(0, 65536 - count),
            count, chans)
    return spans


def check_files(manifest_dir):
    """The files against their manifest entries: sha256, record count, digits per line."""
    manifest_dir = Path(manifest_dir)
    manifest = json.loads((manifest_dir / "manifest.json").read_text())
    for name in (IN_FILE, OUT_FILE):
        entry = manifest["files"][name]
        data = (manifest_dir / name).read_bytes()
        assert hashlib.sha256(data).hexdigest() == entry["sha256"], f"{manifest_dir / name}: sha256"
        lines = data.decode("ascii").split("\n")
        assert lines[-1] == "", f"{manifest_dir / name}: not ended by \\n"
        assert len(lines) - 1 == entry["records"], f"{manifest_dir / name}: record count"
        digits = entry["hex_digits"]
        assert digits * 4 >= entry["record_bits"] > digits * 4 - 4
        assert entry["record_bits"] == sum(int(f["bits"]) for f in entry["fields"])
        bad = [i for i, line in enumerate(lines[:-1])
               if len(line) != digits or line.strip("0123456789abcdef")]
        assert not bad, f"{manifest_dir / name}: record {bad[0]} is not {digits} lowercase hex digits"


# ---------------------------------------------------------------------------------------------
# The testbench

def tb_parameters(manifest):
    """iverilog -P values for tb_span_dda, all from manifest.json."""
    fin = manifest["files"][IN_FILE]
    fout = manifest["files"][OUT_FILE]
    _check_fields(fin["fields"], IN_FIELDS, IN_FILE)
    _check_fields(fout["fields"], OUT_FIELDS, OUT_FILE)
    bi = {f["name"]: int(f["bits"]) for f in fin["fields"]}
    bo = {f["name"]: int(f["bits"]) for f in fout["fields"]}
    wmax = bi["start"]
    assert bi["step"] == wmax and bo["value"] == wmax, "start, step and value differ in width"
    for a, b in (("prim", "prim"), ("row", "row"), ("x0", "x"), ("ch", "ch")):
        assert bi[a] == bo[b], f"{IN_FILE} {a} and {OUT_FILE} {b} differ in width"
    return {
        "WMAX": wmax,
        "IN_BITS": 4 * int(fin["hex_digits"]),
        "OUT_BITS": 4 * int(fout["hex_digits"]),
        "N_IN": int(fin["records"]),
        "N_OUT": int(fout["records"]),
        "PRIM_BITS": bi["prim"],
        "ROW_BITS": bi["row"],
        "X_BITS": bi["x0"],
        "COUNT_BITS": bi["count"],
        "CH_BITS": bi["ch"],
        "WF_BITS": bi["w"],
    }


def run_tb(manifest_dir):
    """Compiles tb_span_dda with the set's parameters and runs it on the set's files.
    Returns (ok, output): ok when vvp exits 0 and prints PASS and no FAIL."""
    manifest_dir = Path(manifest_dir).resolve()
    manifest = json.loads((manifest_dir / "manifest.json").read_text())
    params = tb_parameters(manifest)
    iverilog, vvp = shutil.which("iverilog"), shutil.which("vvp")
    if not iverilog or not vvp:
        pytest.fail("iverilog and vvp not on PATH (Debian package iverilog)")
    with tempfile.TemporaryDirectory(prefix="tb_span_dda_") as tmp:
        exe = Path(tmp) / "tb_span_dda.vvp"
        cmd = [iverilog, "-g2005", "-Wall", "-o", str(exe), "-s", "tb_span_dda"]
        cmd += [f"-Ptb_span_dda.{k}={v}" for k, v in params.items()]
        cmd += [str(s) for s in SOURCES]
        comp = subprocess.run(cmd, capture_output=True, text=True)
        if comp.returncode != 0:
            return False, f"iverilog failed ({comp.returncode}):\n{comp.stdout}{comp.stderr}"
        run = subprocess.run(
            [vvp, "-n", str(exe), f"+in={manifest_dir / IN_FILE}", f"+out={manifest_dir / OUT_FILE}"],
            capture_output=True, text=True, cwd=tmp, timeout=3600)
    output = comp.stdout + comp.stderr + run.stdout + run.stderr
    lines = output.splitlines()
    ok = (run.returncode == 0
          and any(line.startswith("PASS ") for line in lines)
          and not any(line.startswith("FAIL") for line in lines))
    return ok, output


def golden_sets(root=ROOT):
    """Directories under root/vectors whose manifest lists the span DDA input file."""
    found = []
    for m in sorted(Path(root).glob("vectors/*/manifest.json")):
        if IN_FILE in json.loads(m.read_text()).get("files", {}):
            found.append(m.parent)
    return found


def alter_record(manifest_dir, file_name, index, field, xor):
    """Flips bits (xor) of one field of one record in place; the manifest is left alone, so only
    the testbench can notice."""
    manifest_dir = Path(manifest_dir)
    entry = json.loads((manifest_dir / "manifest.json").read_text())["files"][file_name]
    lsb, bits, _ = field_offsets(entry["fields"])[field]
    assert 0 < xor < (1 << bits)
    path = manifest_dir / file_name
    lines = path.read_text(encoding="ascii").split("\n")
    digits = entry["hex_digits"]
    lines[index] = f"{int(lines[index], 16) ^ (xor << lsb):0{digits}x}"
    path.write_text("\n".join(lines), encoding="ascii")


def copy_set(src, dst):
    dst = Path(dst)
    dst.mkdir(parents=True)
    for name in ("manifest.json", IN_FILE, OUT_FILE):
        shutil.copyfile(Path(src) / name, dst / name)
    return dst


def fail_line(output):
    return next((line for line in output.splitlines() if line.startswith("FAIL")), None)


# ---------------------------------------------------------------------------------------------
# Synthetic set

SYNTH_WMAX = (40, 43)  # 40: w = WMAX, no padding; 43: w < WMAX and padded records


@pytest.fixture(scope="module", params=SYNTH_WMAX, ids=lambda w: f"wmax{w}")
def synthetic(request, tmp_path_factory):
    wmax = request.param
    d = tmp_path_factory.mktemp(f"synthetic_wmax{wmax}")
    spans = random_spans(random.Random(1000 + wmax), wmax, 300)
    write_vector_set(d, wmax, spans)
    return d, spans


def test_synthetic_set_format(synthetic):
    d, spans = synthetic
    check_files(d)
    manifest = json.loads((d / "manifest.json").read_text())
    fin = manifest["files"][IN_FILE]
    fout = manifest["files"][OUT_FILE]
    assert [decode(fin["fields"], r) for r in read_hex(d / IN_FILE, fin)] == spans
    assert fout["records"] == sum(s["count"] for s in spans)
    widths = {s["w"] for s in spans}
    assert min(widths) == 8 and max(widths) == 40
    # The set exercises wrap-around: some span's unwrapped values leave its register.
    assert any(not -(1 << (s["w"] - 1)) <= s["start"] + (s["count"] - 1) * s["step"] < (1 << (s["w"] - 1))
               for s in spans)


def test_synthetic_set_passes(synthetic):
    d, _ = synthetic
    ok, output = run_tb(d)
    n = json.loads((d / "manifest.json").read_text())["files"][OUT_FILE]["records"]
    assert ok, output
    assert f"PASS {n} pixels" in output.splitlines()


def test_synthetic_altered_value_fails(synthetic, tmp_path):
    d, spans = synthetic
    bad = copy_set(d, tmp_path / "bad")
    n_out = sum(s["count"] for s in spans)
    rng = random.Random(7)
    index = rng.randrange(n_out // 2, n_out)
    # the low w bits are the ones the testbench compares: find w for that output record
    pos = 0
    for s in spans:
        if pos + s["count"] > index:
            break
        pos += s["count"]
    bit = rng.randrange(s["w"])
    alter_record(bad, OUT_FILE, index, "value", 1 << bit)
    ok, output = run_tb(bad)
    assert not ok, output
    line = fail_line(output)
    x = s["x0"] + index - pos
    assert line is not None and line.startswith(
        f"FAIL record {index} prim {s['prim']} row {s['row']} x {x} ch {s['ch']} expected "), output


def test_synthetic_altered_x_fails(synthetic, tmp_path):
    d, spans = synthetic
    bad = copy_set(d, tmp_path / "bad")
    alter_record(bad, OUT_FILE, 5, "x", 1)
    ok, output = run_tb(bad)
    assert not ok
    assert fail_line(output).startswith("FAIL record 5 "), output
    assert " field x " in fail_line(output)


def test_synthetic_value_not_sign_extended_fails(synthetic, tmp_path):
    d, spans = synthetic
    bad = copy_set(d, tmp_path / "bad")
    index = next(i for i, s in enumerate(spans) if s["w"] < 40)
    first = sum(s["count"] for s in spans[:index])
    alter_record(bad, OUT_FILE, first, "value", 1 << 39)
    ok, output = run_tb(bad)
    assert not ok
    assert fail_line(output).startswith(f"FAIL record {first} "), output


def test_synthetic_pixel_count_mismatch_fails(synthetic, tmp_path):
    d, _ = synthetic
    bad = copy_set(d, tmp_path / "bad")
    manifest = json.loads((bad / "manifest.json").read_text())
    entry = manifest["files"][OUT_FILE]
    recs = read_hex(bad / OUT_FILE, entry)[:-1]
    manifest["files"][OUT_FILE] = write_hex(bad / OUT_FILE, entry["fields"], recs)
    (bad / "manifest.json").write_text(json.dumps(manifest))
    ok, output = run_tb(bad)
    assert not ok
    assert fail_line(output).startswith("FAIL pixel count"), output


def test_golden_set_checks_on_a_vectors_folder(synthetic, tmp_path):
    """The discovery and checks used for the committed sets, on a vectors-like folder."""
    d, _ = synthetic
    copy_set(d, tmp_path / "vectors" / "synthetic")
    other = tmp_path / "vectors" / "no_dda"
    other.mkdir()
    (other / "manifest.json").write_text(json.dumps({"format_version": 1, "files": {}}))
    sets = golden_sets(tmp_path)
    assert sets == [tmp_path / "vectors" / "synthetic"]
    check_files(sets[0])
    ok, output = run_tb(sets[0])
    assert ok, output


# ---------------------------------------------------------------------------------------------
# Committed golden sets

GOLDEN = golden_sets()


def test_golden_sets_exist():
    assert GOLDEN, f"no vectors/*/manifest.json under {ROOT} lists {IN_FILE}"


@pytest.mark.parametrize("set_dir", GOLDEN, ids=[d.name for d in GOLDEN])
def test_golden_set_passes(set_dir):
    check_files(set_dir)
    ok, output = run_tb(set_dir)
    assert ok, output
    n = json.loads((set_dir / "manifest.json").read_text())["files"][OUT_FILE]["records"]
    assert f"PASS {n} pixels" in output.splitlines()


@pytest.mark.parametrize("set_dir", GOLDEN, ids=[d.name for d in GOLDEN])
def test_golden_set_altered_fails(set_dir, tmp_path):
    bad = copy_set(set_dir, tmp_path / set_dir.name)
    n = json.loads((bad / "manifest.json").read_text())["files"][OUT_FILE]["records"]
    index = n // 3
    alter_record(bad, OUT_FILE, index, "value", 1)  # bit 0 is inside every channel's w bits
    ok, output = run_tb(bad)
    assert not ok, output
    assert fail_line(output).startswith(f"FAIL record {index} prim "), output
