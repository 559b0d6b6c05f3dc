"""Design-space exploration: `spanfx sweep` and `spanfx fit` (docs/sweeps.md).

A design space file names axes over design fields, a sampling (grid, random, Latin hypercube),
constraints between fields and the scenes to run. Every (design point, scene) becomes one row
of DIR/results.csv, appended as soon as it is measured; DIR/results.parquet is written from it
at the end. Running the same command again skips the rows already there. Points are sent to
worker processes (this machine) or to a Dask cluster in batches; workers load the native
library themselves and receive plain dicts. A failing point is a row with its error message.
"""

from __future__ import annotations

import ast
import csv
import hashlib
import io
import itertools
import json
import math
import os
import random
import time
from dataclasses import dataclass, field
from pathlib import Path

from . import design as design_mod

SAMPLINGS = ("grid", "random", "lhs")
SPACE_KEYS = {"sampling", "samples", "seed", "scenes", "width", "height", "batch", "area_source", "flip"}


class SpaceError(ValueError):
    """A bad design space file; the message names the file and the key."""


@dataclass
class Space:
    path: Path | None
    sampling: str
    samples: int
    seed: int
    scenes: list[str]
    width: int | None
    height: int | None
    batch: int
    base: dict
    axes: dict[str, list]
    constraints: list[str] = field(default_factory=list)
    area_source: str = "model"     # "synth": area.* from Yosys for the units with RTL (pyharness/synth.py)
    flip: bool = False             # the flip_mean column (FLIP costs about a second a row at 720p)


# ---------------------------------------------------------------------------------------------
# space files

_ALLOWED_NODES = (ast.Expression, ast.BoolOp, ast.And, ast.Or, ast.UnaryOp, ast.Not, ast.USub, ast.Compare,
                  ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE, ast.In, ast.NotIn, ast.BinOp, ast.Add,
                  ast.Sub, ast.Mult, ast.Div, ast.Mod, ast.Name, ast.Load, ast.Constant, ast.Tuple, ast.List)


def check_constraint(expr: str, where: str) -> ast.Expression:
    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError as e:
        raise SpaceError(f"{where}: cannot read constraint {expr!r}: {e.msg}") from None
    fields = design_mod.fields()
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED_NODES):
            raise SpaceError(f"{where}: constraint {expr!r} uses {type(node).__name__}; allowed: comparisons, "
                             "and/or/not, + - * / %, design field names, numbers and strings")
        if isinstance(node, ast.Name) and node.id not in fields:
            raise SpaceError(f"{where}: constraint {expr!r} names unknown design field {node.id!r}"
                             f"{design_mod.did_you_mean(node.id)}")
        if isinstance(node, ast.Constant) and not (isinstance(node.value, str) or (
                isinstance(node.value, (int, float)) and not isinstance(node.value, bool)
                and abs(node.value) < 1e15)):
            raise SpaceError(f"{where}: constraint {expr!r}: constant {node.value!r}; expected a number below 1e15 "
                             f"in magnitude or a string")
        if isinstance(node, ast.BinOp) and any(isinstance(o, ast.Constant) and isinstance(o.value, str)
                                               for o in (node.left, node.right)):
            raise SpaceError(f"{where}: constraint {expr!r}: arithmetic on a string; strings may only be compared")
    tree.where, tree.expr = where, expr
    try:  # types do not depend on the values: a string compared with a number fails on any design
        eval(compile(tree, "<constraint>", "eval"), {"__builtins__": {}}, dict(design_mod.default()))
    except TypeError:
        holds(tree, design_mod.default())
    except (ArithmeticError, ValueError):
        pass  # values the space may not reach: such a failure is reported at the point that has them
    return tree


def holds(tree: ast.Expression, design: dict) -> bool:
    """The constraint on one design; SpaceError naming the constraint when it cannot be evaluated
    there (a division by zero, a string compared with a number)."""
    try:
        return bool(eval(compile(tree, "<constraint>", "eval"), {"__builtins__": {}}, dict(design)))
    except (ArithmeticError, TypeError, ValueError, MemoryError) as e:
        where, expr = getattr(tree, "where", "constraint"), getattr(tree, "expr", "?")
        shown = ", ".join(f"{n.id} = {design.get(n.id)!r}" for n in ast.walk(tree) if isinstance(n, ast.Name))
        raise SpaceError(f"{where}: constraint {expr!r} cannot be evaluated at {shown or 'this design'}: "
                         f"{type(e).__name__}: {e}") from None


def _axis_values(name: str, spec, where: str) -> list:
    fields = design_mod.fields()
    if name not in fields:
        raise SpaceError(f"{where}: axes.{name}: unknown design field{design_mod.did_you_mean(name)}; "
                         f"known: {', '.join(fields)}")
    f = fields[name]
    if isinstance(spec, list):
        if not spec:
            raise SpaceError(f"{where}: axes.{name}: expected at least one value")
        values = spec
    elif isinstance(spec, dict):
        unknown = set(spec) - {"min", "max", "step"}
        if unknown or not {"min", "max"} <= set(spec):
            raise SpaceError(f"{where}: axes.{name}: a range needs min and max (and optional step), got {sorted(spec)}")
        lo, hi, step = spec["min"], spec["max"], spec.get("step", 1)
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (lo, hi, step)) or step <= 0 \
                or hi < lo:
            raise SpaceError(f"{where}: axes.{name}: expected numbers with min <= max and step > 0")
        n = int(math.floor((hi - lo) / step + 1e-9)) + 1
        values = [lo + k * step for k in range(n)]
        if f.kind in ("int", "auto"):
            values = [int(round(v)) for v in values]
    else:
        raise SpaceError(f"{where}: axes.{name}: expected a list of values or a table {{min, max, step}}")
    for v in values:
        try:
            design_mod._to_c(f, v, f"{where}: axes.{name}")
        except design_mod.DesignError as e:
            raise SpaceError(str(e)) from None
    return values


def load_space(path: str | Path) -> Space:
    from .inputs import TOML_MAX_BYTES, parse_toml, read_regular, shown

    path = Path(path)
    where = shown(path)
    doc, _ = parse_toml(read_regular(path, "design space file", TOML_MAX_BYTES, SpaceError), where, SpaceError)
    unknown = set(doc) - {"space", "base", "axes", "constraints"}
    if unknown:
        raise SpaceError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}; allowed: space, base, axes, constraints")
    for key, kind in (("space", dict), ("base", dict), ("axes", dict), ("constraints", list)):
        if key in doc and not isinstance(doc[key], kind):
            raise SpaceError(f"{where}: {key} = {doc[key]!r}; expected "
                             + ("a table ([" + key + "])" if kind is dict else "an array of tables ([[constraints]])"))
    sp = doc.get("space", {})
    unknown = set(sp) - SPACE_KEYS
    if unknown:
        raise SpaceError(f"{where}: space: unknown key(s) {', '.join(sorted(unknown))}; allowed: "
                         f"{', '.join(sorted(SPACE_KEYS))}")
    sampling = sp.get("sampling", "grid")
    if sampling not in SAMPLINGS:
        raise SpaceError(f"{where}: space.sampling = {sampling!r}; expected one of {', '.join(SAMPLINGS)}")
    samples = sp.get("samples", 100)
    if not isinstance(samples, int) or isinstance(samples, bool) or samples < 1:
        raise SpaceError(f"{where}: space.samples = {samples!r}; expected a positive integer")
    seed = sp.get("seed", 1)
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise SpaceError(f"{where}: space.seed = {seed!r}; expected an integer")
    scenes = sp.get("scenes")
    if not isinstance(scenes, list) or not scenes or not all(isinstance(s, str) for s in scenes):
        raise SpaceError(f"{where}: space.scenes: expected a list of scene names or files")
    scenes = [s if not s.endswith(".toml") else str((path.parent / s).resolve()) for s in scenes]
    for k in ("width", "height", "batch"):
        v = sp.get(k)
        if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < 1):
            raise SpaceError(f"{where}: space.{k} = {v!r}; expected a positive integer")
    base = doc.get("base", {})
    for k, v in base.items():
        if k not in design_mod.fields():
            raise SpaceError(f"{where}: base.{k}: unknown design field{design_mod.did_you_mean(k)}")
        try:
            design_mod._to_c(design_mod.fields()[k], v, f"{where}: base.{k}")
        except design_mod.DesignError as e:
            raise SpaceError(str(e)) from None
    axes_doc = doc.get("axes", {})
    if not axes_doc:
        raise SpaceError(f"{where}: axes: expected at least one axis")
    axes = {name: _axis_values(name, spec, where) for name, spec in axes_doc.items()}
    constraints = []
    for i, c in enumerate(doc.get("constraints", [])):
        if not isinstance(c, dict) or set(c) != {"expr"} or not isinstance(c["expr"], str):
            raise SpaceError(f"{where}: constraints[{i}]: expected a table with one key expr (a string)")
        check_constraint(c["expr"], f"{where}: constraints[{i}]")
        constraints.append(c["expr"])
    area_source = sp.get("area_source", "model")
    if area_source not in ("model", "synth"):
        raise SpaceError(f"{where}: space.area_source = {area_source!r}; expected model or synth")
    flip = sp.get("flip", False)
    if not isinstance(flip, bool):
        raise SpaceError(f"{where}: space.flip = {flip!r}; expected true or false")
    return Space(path, sampling, samples, seed, scenes, sp.get("width"), sp.get("height"), sp.get("batch", 4),
                 base, axes, constraints, area_source, flip)


MAX_POINTS = 100_000


def count_points(space: Space) -> int:
    """How many design points the space draws before its constraints: the grid's product, or
    the samples; computed without drawing them."""
    if space.sampling == "grid":
        n = 1
        for v in space.axes.values():
            n *= len(v)
        return n
    return space.samples


def check_size(space: Space, max_points: int = MAX_POINTS) -> int:
    n = count_points(space)
    rows = n * len(space.scenes)
    if n > max_points:
        where = space.path or "space"
        raise SpaceError(f"{where}: the space draws {n:,} design points ({rows:,} rows over {len(space.scenes)} "
                         f"scene{'s' if len(space.scenes) != 1 else ''}), more than the limit of {max_points:,}; "
                         f"narrow the axes or give --max-points {n} (nothing was run)")
    return n


def points(space: Space) -> tuple[list[dict], int]:
    """The design points of the space (overrides of the default design) that satisfy the
    constraints, in a fixed order; and how many were dropped by them."""
    names = list(space.axes)
    if space.sampling == "grid":
        combos = list(itertools.product(*(space.axes[n] for n in names)))
    else:
        rng = random.Random(space.seed)
        if space.sampling == "random":
            combos = [tuple(rng.choice(space.axes[n]) for n in names) for _ in range(space.samples)]
        else:  # Latin hypercube: every axis cut into `samples` strata, one sample per stratum
            cols = []
            for n in names:
                vals = space.axes[n]
                strata = list(range(space.samples))
                rng.shuffle(strata)
                cols.append([vals[min(len(vals) - 1, int((s + rng.random()) * len(vals) / space.samples))]
                             for s in strata])
            combos = list(zip(*cols))
    trees = [check_constraint(c, f"{space.path or 'space'}: constraints[{i}]") for i, c in enumerate(space.constraints)]
    out, dropped, seen = [], 0, set()
    frame = {"width": space.width, "height": space.height} if space.width and space.height else {}
    for combo in combos:
        over = {**space.base, **dict(zip(names, combo))}
        try:
            full = design_mod.resolve(frame, over)
            key = json.dumps(design_mod.effective(full, bool(frame)), sort_keys=True)
        except design_mod.DesignError:
            full = {**design_mod.default(), **over}  # invalid points are kept: they fail as rows
            key = json.dumps(over, sort_keys=True)
        if trees and not all(holds(t, full) for t in trees):
            dropped += 1
            continue
        # points that resolve to one chip (a field at its default, "auto" and the value it
        # derives) are one point: rows are per design, not per spelling of it
        if key in seen:
            continue
        seen.add(key)
        out.append(over)
    return out, dropped


def point_id(over: dict) -> str:
    return hashlib.sha256(json.dumps(over, sort_keys=True).encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------------------------
# rows

ROW_SECONDS = ("geometry", "model", "reference", "metrics")
TIMING_COLUMNS = ["seconds"] + [f"seconds.{k}" for k in ROW_SECONDS]  # the columns that differ between runs


def columns() -> list[str]:
    from . import native

    units = [u for u in native.unit_names() if u != "input"]
    scal = ["max_abs_lsb", "mean_abs_lsb", "rms_lsb", "psnr_db", "exact_fraction", "within_1lsb_fraction",
            "max_abs_lsb_vs_exact", "rms_lsb_vs_exact", "flip_mean", "silent_error_pixels",
            "coverage_mismatch_pixels", "pixels_covered",
            "pixels_shaded", "cycles_total", "clock_mhz", "frame_time_ms", "area_ge", "norm_degenerate_pixels"]
    return (["point_id", "scene", "status", "error", "method", "units_present"] + scal
            + [f"cycles.{u}" for u in units] + [f"area.{u}" for u in units]
            + [f"sat.{u}" for u in native.unit_names()] + [f"design.{k}" for k in design_mod.fields()]
            + TIMING_COLUMNS + ["area_source"])


def method_of(d: dict, phong: bool) -> str:
    return f"{d['norm_method']}/{d['power_method']}" if phong else f"recip {d['recip_method']}"



_CACHE = None


def worker_cache():
    """The process's FrameCache (render.py): the scenes, their primitives and their references,
    shared by every row this process measures."""
    global _CACHE
    if _CACHE is None:
        from .render import FrameCache

        _CACHE = FrameCache()
    return _CACHE


def run_one(scene: str, over: dict, width, height, area_source: str = "model", flip: bool = False) -> dict:
    """One (point, scene) measurement as a flat row; errors become a failed row."""
    from .render import render, row_metrics

    row = {"point_id": point_id(over), "scene": scene, "area_source": area_source}
    t0 = time.perf_counter()
    try:
        f = render(scene, over, width, height, cache=worker_cache(), gouraud=False)
        t1 = time.perf_counter()
        m = row_metrics(f, flip=flip)
        if area_source != "model":
            from . import synth

            m.update(synth.frame_area(f.design, f.stream, area_source, workers=1))
        row.update(status="ok", error="", method=method_of(f.design, bool((f.stream.prim_shading == 2).any())),
                   units_present=";".join(m["units_present"]))
        for k in columns():
            if k in m and not isinstance(m[k], (dict, list)):
                row[k] = m[k]
        for u, v in m["cycles_by_unit"].items():
            row[f"cycles.{u}"] = v
        for u, v in m["area_by_unit"].items():
            row[f"area.{u}"] = v
        for u, v in m["saturation_events"].items():
            row[f"sat.{u}"] = v
        for k, v in f.design.items():
            row[f"design.{k}"] = v
        for k in ROW_SECONDS[:3]:
            row[f"seconds.{k}"] = round(f.seconds[k], 5)
        row["seconds.metrics"] = round(time.perf_counter() - t1, 5)
    except Exception as e:  # a failing point is a row, and the sweep goes on
        row.update(status="failed", error=f"{type(e).__name__}: {e}")
        for k, v in over.items():
            row[f"design.{k}"] = v
    row["seconds"] = round(time.perf_counter() - t0, 4)
    return row


def run_batch(batch: list[tuple]) -> list[dict]:
    """Worker entry: plain data in, plain rows out (the native library loads in the worker)."""
    return [run_one(*item) for item in batch]


# ---------------------------------------------------------------------------------------------
# the results file

def _records(text: str) -> list[str]:
    """The complete CSV records of text, each with its newline: a record ends at a newline
    outside quotes (RFC 4180; a doubled quote inside a quoted field toggles twice)."""
    out, start, quoted = [], 0, False
    for i, ch in enumerate(text):
        if ch == '"':
            quoted = not quoted
        elif ch == "\n" and not quoted:
            out.append(text[start:i + 1])
            start = i + 1
    return out


def read_done(path: Path) -> set[tuple[str, str]]:
    """Rows already in results.csv. An incomplete last record (an interrupted write, even inside
    a quoted multi-line field) is cut off, and so is everything from the first record of another
    width: neither counts as done."""
    if not path.exists():
        return set()
    data = path.read_bytes()
    text = data.decode("utf-8", errors="surrogateescape")
    recs = _records(text)
    keep = []
    for r in recs:
        fields = next(csv.reader(io.StringIO(r)), [])
        if keep and len(fields) != width:
            break
        if not keep:
            width = len(fields)
        keep.append(r)
    good = "".join(keep).encode("utf-8", errors="surrogateescape")
    if len(good) != len(data):
        with open(path, "r+b") as fh:
            fh.truncate(len(good))
    return {(row["point_id"], row["scene"]) for row in csv.DictReader(io.StringIO("".join(keep)))}


class Appender:
    def __init__(self, path: Path):
        self.path = path
        self.cols = columns()
        new = not path.exists() or path.stat().st_size == 0
        if not new:
            with open(path, newline="") as fh:
                head = next(csv.reader(fh), [])
            if head != self.cols:
                raise SpaceError(f"{path}: its columns are not this spanfx's (written by another version); "
                                 f"give another --out, nothing was written")
        self.fh = open(path, "a", newline="")
        self.seconds = 0.0  # spent writing and syncing rows
        self.w = csv.DictWriter(self.fh, fieldnames=self.cols, extrasaction="ignore", lineterminator="\n")
        if new:
            self.w.writeheader()
            self.fh.flush()

    def add(self, rows: list[dict]) -> None:
        for r in rows:
            # one line per record: an error message's newlines would make a kill mid-record
            # look like a complete one to a line-based reader
            self.w.writerow({k: ("" if r.get(k) is None else
                                 " / ".join(r[k].splitlines()) if isinstance(r.get(k), str) else r.get(k))
                             for k in self.cols})
        self.fh.flush()
        os.fsync(self.fh.fileno())

    def close(self) -> None:
        self.fh.close()


SWEEP_FILES = ("results.csv", "results.parquet", "pareto.csv", "pareto_error_vs_cycles.png",
               "pareto_error_vs_area.png", "summary.md", ".spanfx-sweep.json", ".spanfx-sweep.lock", ".*.tmp",
               ".*.png")
IDENTITY_FILE = ".spanfx-sweep.json"
LOCK_FILE = ".spanfx-sweep.lock"


def identity(space: Space) -> dict:
    """What makes two runs' rows comparable: the resolved space, its scenes (files by their
    content), the frame size and the spanfx version; and its hash."""
    from . import __version__

    scenes = []
    for sc in space.scenes:
        p = Path(sc)
        scenes.append({"scene": sc, "sha256": hashlib.sha256(p.read_bytes()).hexdigest()}
                      if sc.endswith(".toml") and p.is_file() else {"scene": sc})
    body = {"sampling": space.sampling, "samples": space.samples if space.sampling != "grid" else None,
            "seed": space.seed if space.sampling != "grid" else None, "scenes": scenes,
            "width": space.width, "height": space.height, "base": space.base, "axes": space.axes,
            "constraints": space.constraints, "area_source": space.area_source, "flip": space.flip,
            "version": __version__}
    h = hashlib.sha256(json.dumps(body, sort_keys=True, default=str).encode()).hexdigest()[:20]
    return {"identity": h, **body}


_HELD: dict[str, object] = {}


class SweepLock:
    """An exclusive lock on a sweep's output directory, re-entrant within the process; a second
    writer is refused with the first one's pid, command and start time."""

    def __init__(self, out: Path):
        self.out = Path(out)
        self.key = str(self.out.resolve())
        self.fh = None

    def __enter__(self):
        import fcntl

        if self.key in _HELD:
            return self
        self.out.mkdir(parents=True, exist_ok=True)
        fh = open(self.out / LOCK_FILE, "a+")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            who = fh.read().strip() or "another process"
            fh.close()
            raise SpaceError(f"--out {self.out}: another sweep is writing there ({who}); wait for it or give "
                             f"another --out (nothing was run)") from None
        fh.seek(0)
        fh.truncate()
        import datetime
        import sys

        fh.write(f"pid {os.getpid()}, started {datetime.datetime.now().isoformat(timespec='seconds')}, "
                 f"command: {' '.join(sys.argv)}\n")
        fh.flush()
        self.fh = fh
        _HELD[self.key] = fh
        return self

    def __exit__(self, *exc):
        if self.fh is not None:
            _HELD.pop(self.key, None)
            self.fh.close()


def prepare_out(space: Space, out: Path, restart: bool = False) -> dict:
    """Checks the output directory before any work: only a sweep's own files, and a resume only
    of the same space (identity); restart removes this sweep's previous files (and only those).
    Writes the identity; returns it. Call under SweepLock."""
    from .outset import check_target, file_mode

    check_target(out, "sweep", SWEEP_FILES)
    ident = identity(space)
    path = out / IDENTITY_FILE
    results = out / "results.csv"
    if path.exists() or results.exists():
        try:
            old = json.loads(path.read_text()) if path.exists() else {}
        except (json.JSONDecodeError, UnicodeDecodeError):
            old = {}
        if old.get("identity") != ident["identity"]:
            if not restart:
                what = (f"another space (identity {old['identity']}, this one {ident['identity']}: "
                        f"{_identity_diff(old, ident)})" if old.get("identity") else
                        "a run that recorded no space identity")
                raise SpaceError(f"--out {out}: results.csv there is from {what}; give another --out, or "
                                 f"--restart to begin again there (nothing was run)")
            for name in SWEEP_FILES:
                if not name.startswith(".*") and name != LOCK_FILE and (out / name).is_file():
                    (out / name).unlink()
    out.mkdir(parents=True, exist_ok=True)
    from . import provenance
    from .stream import atomic_write

    # the identity decides resumes; the provenance (of the latest run) is beside it, not hashed
    text = json.dumps({**ident, "provenance": provenance.record()}, indent=1, default=str) + "\n"
    atomic_write(path, lambda f: f.write(text.encode()))
    os.chmod(path, file_mode())
    return ident


def _identity_diff(old: dict, new: dict) -> str:
    keys = [k for k in new if k != "identity" and old.get(k) != json.loads(json.dumps(new[k], default=str))]
    return "differs in " + ", ".join(keys) if keys else "differs"


def run(space: Space, out: Path, scheduler: str | None = None, workers: int | None = None, progress=True,
        max_points: int = MAX_POINTS, restart: bool = False) -> dict:
    """Runs every missing (point, scene) of the space; returns counts."""
    out = Path(out)
    check_size(space, max_points)
    with SweepLock(out):
        prepare_out(space, out, restart)
        return _run(space, out, scheduler, workers, progress)


def _run(space: Space, out: Path, scheduler: str | None, workers: int | None, progress) -> dict:
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from tqdm import tqdm

    pts, dropped = points(space)
    results = out / "results.csv"
    done = read_done(results)
    todo = [(s, p, space.width, space.height, space.area_source, space.flip) for p in pts for s in space.scenes
            if (point_id(p), s) not in done]
    batches = [todo[i:i + space.batch] for i in range(0, len(todo), space.batch)]
    app = Appender(results)
    bar = tqdm(total=len(todo), unit="row", disable=not progress, desc="sweep", dynamic_ncols=True)
    failed = 0
    spent = dict.fromkeys(ROW_SECONDS, 0.0)
    t_start = time.perf_counter()

    def take(rows):
        nonlocal failed
        for r in rows:
            for k in ROW_SECONDS:
                spent[k] += r.get(f"seconds.{k}") or 0.0
        t = time.perf_counter()
        app.add(rows)
        app.seconds += time.perf_counter() - t
        failed += sum(r["status"] != "ok" for r in rows)
        bar.update(len(rows))

    try:
        if scheduler:
            from distributed import Client, as_completed as dask_completed

            with Client(scheduler) as client:
                futures = client.map(run_batch, batches, pure=False)
                for fut in dask_completed(futures):
                    take(fut.result())
        else:
            import multiprocessing as mp

            n = workers or os.cpu_count() or 1
            with ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("spawn")) as pool:
                futures = [pool.submit(run_batch, b) for b in batches]
                for fut in as_completed(futures):
                    take(fut.result())
    finally:
        bar.close()
        app.close()
    wall = time.perf_counter() - t_start
    write_parquet(out)
    n = max(len(todo), 1)
    return {"points": len(pts), "dropped_by_constraints": dropped, "rows_run": len(todo), "rows_skipped": len(done),
            "rows_failed_now": failed, "seconds": wall,
            "rows_per_minute": len(todo) / wall * 60 if todo and wall > 0 else None,
            # a row's time in the worker by stage, and the main process's writing of it
            "row_seconds": {**{k: v / n for k, v in spent.items()}, "writing": app.seconds / n}}


def load_results(out: Path):
    import pandas as pd

    return pd.read_csv(out / "results.csv")


def write_parquet(out: Path) -> None:
    from .stream import atomic_write

    df = load_results(out)
    df = df.sort_values(["point_id", "scene"]).reset_index(drop=True)
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    atomic_write(out / "results.parquet", lambda f: f.write(buf.getvalue()))


# ---------------------------------------------------------------------------------------------
# Pareto fronts and the summary

def per_point(df, error: str = "max_abs_lsb"):
    """One row per design point: the worst error over its scenes (highest LSB, lowest PSNR) and
    the summed cycles and frame time, the largest area; only points whose every scene ran."""
    ok = df[df.status == "ok"].copy()
    if error == "psnr_db":
        ok["psnr_db"] = ok["psnr_db"].fillna(1e9)  # bit-exact images
    g = ok.groupby("point_id")
    agg = {"error": (error, "min" if error == "psnr_db" else "max"), "cycles_total": ("cycles_total", "sum"),
           "frame_time_ms": ("frame_time_ms", "sum"), "area_ge": ("area_ge", "max"), "method": ("method", "first"),
           "scenes": ("scene", "count")}
    pp = g.agg(**agg).reset_index()
    n_scenes = df.scene.nunique()
    pp = pp[pp.scenes == n_scenes]
    designs = ok.drop_duplicates("point_id").set_index("point_id")
    dcols = [c for c in ok.columns if c.startswith("design.")]
    return pp.join(designs[dcols], on="point_id")


def pareto(pp, cost: str, error_up_is_bad: bool = True):
    """The points no other point beats in both cost and error."""
    s = pp.sort_values([cost, "error"], ascending=[True, error_up_is_bad]).reset_index(drop=True)
    front, best = [], math.inf if error_up_is_bad else -math.inf
    for _, r in s.iterrows():
        better = r["error"] < best if error_up_is_bad else r["error"] > best
        if better:
            front.append(r)
            best = r["error"]
    import pandas as pd

    return pd.DataFrame(front)


def plots(pp, out: Path, error: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .stream import atomic_write

    up = error != "psnr_db"
    for cost, name, label in (("cycles_total", "pareto_error_vs_cycles.png", "cycles per frame (sum over scenes)"),
                              ("area_ge", "pareto_error_vs_area.png", "area (gate equivalents)")):
        fig, ax = plt.subplots(figsize=(8, 5))
        for m, grp in pp.groupby("method"):
            ax.scatter(grp[cost], grp["error"], s=14, alpha=0.7, label=m)
        fr = pareto(pp, cost, up)
        if len(fr):
            ax.step(fr[cost], fr["error"], where="post", color="black", linewidth=1.2, label="Pareto front")
        ax.set_xlabel(label)
        ax.set_ylabel(("worst " if up else "lowest ") + error.replace("_", " "))
        # points that lie close would otherwise read "+2.0147e5" beside offsets: plain numbers
        from matplotlib.ticker import FuncFormatter

        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:,.0f}" if abs(v) >= 100 else f"{v:g}"))
        ax.yaxis.get_major_formatter().set_useOffset(False)
        if cost == "cycles_total":
            secax = ax.secondary_xaxis("top", functions=(lambda c, k=pp: c / (k["design.clock_mhz"].iloc[0] * 1e3),
                                                         lambda t, k=pp: t * k["design.clock_mhz"].iloc[0] * 1e3))
            secax.set_xlabel("frame time (ms) at the design clock")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=100)
        plt.close(fig)
        atomic_write(out / name, lambda f, b=buf: f.write(b.getvalue()))


def summarise(space: Space, out: Path, error: str = "max_abs_lsb") -> str:
    from .stream import atomic_write

    df = load_results(out)
    pp = per_point(df, error)
    up = error != "psnr_db"
    if pp.empty:
        return _summarise_nothing(space, out, df)
    plots(pp, out, error)
    fr = pareto(pp, "area_ge", up)
    fr_cycles = pareto(pp, "cycles_total", up)
    axes = [f"design.{a}" for a in space.axes]
    text = io.StringIO()
    fr.to_csv(text, index=False)
    atomic_write(out / "pareto.csv", lambda f: f.write(text.getvalue().encode()))
    lines = [f"# Sweep summary: {space.path.name if space.path else 'space'}", "",
             f"Sampling {space.sampling}, scenes {', '.join(Path(s).stem for s in space.scenes)}, axes: "
             + ", ".join(f"{a} ({len(v)} values)" for a, v in space.axes.items()) + ".", "",
             f"Rows: {len(df)} ({(df.status == 'ok').sum()} ok, {(df.status != 'ok').sum()} failed); design points "
             f"complete over every scene: {len(pp)}.", "",
             f"## Pareto front: {error} against area", "", "| area (GE) | cycles | " + f"{error} | "
             + " | ".join(a[7:] for a in axes) + " |", "|---|---|---|" + "---|" * len(axes)]
    for _, r in fr.iterrows():
        lines.append(f"| {r['area_ge']:,.0f} | {r['cycles_total']:,.0f} | {r['error']:g} | "
                     + " | ".join(str(r[a]) for a in axes) + " |")
    lines += ["", f"## Pareto front: {error} against cycles", "",
              f"{len(fr_cycles)} points (pareto_error_vs_cycles.png):", "",
              "| cycles | frame time (ms) | area (GE) | " + f"{error} | " + " | ".join(a[7:] for a in axes) + " |",
              "|---|---|---|---|" + "---|" * len(axes)]
    for _, r in fr_cycles.iterrows():
        lines.append(f"| {r['cycles_total']:,.0f} | {r['frame_time_ms']:.3f} | {r['area_ge']:,.0f} | {r['error']:g} | "
                     + " | ".join(str(r[a]) for a in axes) + " |")
    lines += ["", "## Best point per method", "", "| method | " + f"{error} | area (GE) | cycles |", "|---|---|---|---|"]
    for m, grp in pp.groupby("method"):
        b = grp.sort_values(["error", "area_ge"], ascending=[up, True]).iloc[0]
        lines.append(f"| {m} | {b['error']:g} | {b['area_ge']:,.0f} | {b['cycles_total']:,.0f} |")
    failed = df[df.status != "ok"]
    if len(failed):
        lines += ["", "## Failed rows", ""] + [f"- {r.point_id} {Path(r.scene).stem}: {r.error}"
                                               for r in failed.head(20).itertuples()]
    lines += _provenance_lines(out)
    md = "\n".join(lines) + "\n"
    atomic_write(out / "summary.md", lambda f: f.write(md.encode()))
    return md


def _provenance_lines(out: Path) -> list[str]:
    from . import provenance

    try:
        rec = json.loads((out / IDENTITY_FILE).read_text()).get("provenance")
    except (OSError, json.JSONDecodeError):
        rec = None
    return ["", "## Provenance", ""] + provenance.markdown(rec or provenance.record())


def _summarise_nothing(space: Space, out: Path, df) -> str:
    """summary.md when no design point completed over every scene: what ran and why it failed;
    no Pareto front (pareto.csv has its header only, no plots)."""
    from collections import Counter

    from .stream import atomic_write

    for name in ("pareto_error_vs_cycles.png", "pareto_error_vs_area.png"):
        if (out / name).is_file():
            (out / name).unlink()  # a front from before does not belong to these rows
    atomic_write(out / "pareto.csv", lambda f: f.write(b"point_id,error,area_ge,cycles_total\n"))
    n_drawn = count_points(space)
    lines = [f"# Sweep summary: {space.path.name if space.path else 'space'}", "",
             "**No design point completed over every scene: there is no Pareto front.**", ""]
    if len(df) == 0:
        pts, dropped = points(space)
        lines.append(f"The space drew {n_drawn:,} design points; {dropped:,} were dropped by the constraints and "
                     f"{len(pts):,} remain, so no row ran."
                     + (" Every point fails a constraint: " + "; ".join(f"`{c}`" for c in space.constraints) + "."
                        if dropped and not pts else ""))
    else:
        failed = df[df.status != "ok"]
        lines.append(f"Rows: {len(df)} ({(df.status == 'ok').sum()} ok, {len(failed)} failed).")
        if len(failed):
            lines += ["", "## Why the rows failed", "", "| rows | error |", "|---|---|"]
            for msg, n in Counter(str(e) for e in failed.error).most_common(20):
                lines.append(f"| {n} | {msg.replace('|', '/')} |")
        ok_scenes = set(df[df.status == "ok"].scene)
        missing = [Path(sc).stem for sc in space.scenes if sc not in ok_scenes]
        if missing:
            lines += ["", "Scenes with no completed row: " + ", ".join(missing) + "."]
    lines += _provenance_lines(out)
    md = "\n".join(lines) + "\n"
    atomic_write(out / "summary.md", lambda f: f.write(md.encode()))
    return md


# ---------------------------------------------------------------------------------------------
# fit: the cheapest design for a budget

# Fields fit shrinks when no space is given, each with its values from generous to lean.
DEFAULT_FIT = {
    "color_frac_bits": list(range(16, 3, -1)),
    "dda_frac_bits": list(range(32, 7, -1)),
    "dda_int_bits": list(range(8, 0, -1)),
    "recip_frac_bits": list(range(28, 7, -1)),
    "normal_frac_bits": list(range(16, 5, -1)),
    "normal_dda_frac_bits": list(range(28, 9, -1)),
    "normal_dda_int_bits": list(range(8, 0, -1)),
    "unit_frac_bits": list(range(16, 5, -1)),
    "norm_lut_bits": list(range(10, 1, -1)),
    "power_frac_bits": list(range(16, 7, -1)),
    "power_lut_bits": list(range(10, 1, -1)),
    "shade_frac_bits": list(range(20, 7, -1)),
}
DEFAULT_FIT_BASE = {"norm_method": "lut_nr", "norm_nr_iterations": 2, "power_method": "lut_lerp"}


# the method pairs fit tries when no --space names them: (norm_method, power_method), each a
# different trade of table against multiplier
FIT_METHODS = [("lut_nr", "lut_lerp"), ("lut_lerp", "lut_lerp"), ("taylor2", "lut"), ("lut", "lut")]


def _worst(per: dict[str, dict]) -> dict:
    """The figures of a design over a suite: the worst error of any scene, the largest area (one
    chip serves them all), the summed cycles."""
    ms = list(per.values())
    out = dict(ms[0])
    for k in ("max_abs_lsb", "rms_lsb", "mean_abs_lsb", "p999_abs_lsb", "coverage_mismatch_pixels"):
        if all(k in m for m in ms):
            out[k] = max(m[k] for m in ms)
    for k in ("exact_fraction", "within_1lsb_fraction"):
        if all(k in m for m in ms):
            out[k] = min(m[k] for m in ms)
    if all("psnr_db" in m for m in ms):
        vals = [m["psnr_db"] for m in ms]
        out["psnr_db"] = None if all(v is None for v in vals) else min(v for v in vals if v is not None)
    out["area_ge"] = max(m["area_ge"] for m in ms)
    out["cycles_total"] = sum(m["cycles_total"] for m in ms)
    return out


def fit(scenes, budget_text: str, minimise: str = "area", space: Space | None = None, width=None, height=None,
        progress=None, validate=(), bar=None) -> dict:
    """Coordinate descent from a generous design, over a suite of scenes (the budget must hold on
    every one): shrink each field one step while the budget holds (the field that saves most
    first), then repeat until no field can shrink. At the end every field is at the last value of
    its list or one step lower breaks the budget. Without a space, each method pair of
    FIT_METHODS is fitted (on a suite with Phong) and the cheapest that holds is the result. The
    validation scenes are rendered at the result only."""
    from . import budget as budget_mod
    from .render import frame_metrics, render

    scenes = [scenes] if isinstance(scenes, str) else list(scenes)
    say = progress or (lambda m: None)
    budget = budget_mod.parse_budget(budget_text)
    cache: dict[str, tuple[bool, dict]] = {}
    cost_key = "area_ge" if minimise == "area" else "cycles_total"

    def measure(over):
        key = json.dumps(over, sort_keys=True)
        if key not in cache:
            per = {}
            for sc in scenes:
                try:
                    f = render(sc, over, width, height)
                except (design_mod.DesignError, Exception) as e:  # an invalid combination: does not hold
                    cache[key] = (False, {"error": str(e)})
                    return cache[key]
                m = frame_metrics(f, flip=False, worst=False)
                m.update(p999_abs_lsb=budget_mod.errors(f)["p999_abs_lsb"])
                per[Path(sc).stem] = m
                if budget_mod.meets(m, budget):
                    break  # one scene breaks it: the suite does
            m = _worst(per)
            m["per_scene"] = {k: {x: v.get(x) for x in ("max_abs_lsb", "rms_lsb", "exact_fraction", "area_ge",
                                                         "cycles_total")} for k, v in per.items()}
            ok = len(per) == len(scenes) and not any(budget_mod.meets(v, budget) for v in per.values())
            cache[key] = (ok, m)
            if bar is not None:
                bar.update(1)
        return cache[key]

    def descend(base, lists):
        idx = {k: 0 for k in lists}

        def design_at(ix):
            return {**base, **{k: lists[k][i] for k, i in ix.items()}}

        ok, m = measure(design_at(idx))
        if not ok:
            return None, m, {}
        changed = True
        while changed:
            changed = False
            trials = []
            for k in lists:
                if idx[k] + 1 < len(lists[k]):
                    t = dict(idx)
                    t[k] += 1
                    good, tm = measure(design_at(t))
                    if good:
                        trials.append((tm[cost_key], k, t))
            if trials:
                trials.sort(key=lambda x: x[0])
                idx = trials[0][2]
                changed = True
                if bar is not None:
                    bar.set_postfix_str(f"{base.get('norm_method', '')}/{base.get('power_method', '')} "
                                        f"{cost_key} {trials[0][0]:,.0f}")
        final = design_at(idx)
        ok, m = measure(final)
        neighbours = {}
        for k in lists:
            if idx[k] + 1 < len(lists[k]):
                t = dict(idx)
                t[k] += 1
                neighbours[k] = {"value": lists[k][t[k]], "holds": measure(design_at(t))[0]}
            else:
                neighbours[k] = {"value": None, "holds": None}
        return final, m, neighbours

    if space is not None:
        runs = [("space", dict(space.base), {k: sorted(v, key=_generosity(k), reverse=True)
                                             for k, v in space.axes.items()})]
    else:
        from .scene import load_scene

        phong = any(o.shading == "phong" for sc in scenes for o in load_scene(sc).objects)
        pairs = FIT_METHODS if phong else FIT_METHODS[:1]
        runs = [(f"{nm}/{pm}", {**DEFAULT_FIT_BASE, "norm_method": nm, "power_method": pm}, dict(DEFAULT_FIT))
                for nm, pm in pairs]
    tried, best = [], None
    for label, base, lists in runs:
        say(f"fit: {label}")
        final, m, nb = descend(base, lists)
        tried.append({"method": label, "holds": final is not None, cost_key: m.get(cost_key) if final else None,
                      "max_abs_lsb": m.get("max_abs_lsb"), "error": m.get("error")})
        if final is not None and (best is None or m[cost_key] < best[1][cost_key]):
            best = (final, m, nb, label)
    if best is None:
        first = tried[0]
        raise ValueError(f"fit: even the most generous design breaks the budget {budget_text!r} on "
                         f"{', '.join(Path(s).stem for s in scenes)}"
                         + (f" ({first['error']})" if first.get("error") else f" (max {first['max_abs_lsb']} LSB)"))
    final, m, neighbours, label = best
    validation = []
    for sc in validate:
        say(f"validate: {sc}")
        f = render(sc, final, width, height)
        vm = frame_metrics(f, flip=False, worst=False)
        vm.update(p999_abs_lsb=budget_mod.errors(f)["p999_abs_lsb"])
        validation.append({"scene": Path(sc).stem, "max_abs_lsb": vm["max_abs_lsb"], "rms_lsb": vm["rms_lsb"],
                           "exact_fraction": vm["exact_fraction"], "breaks": budget_mod.meets(vm, budget)})
    return {"scene": scenes[0], "scenes": scenes, "budget": budget_text, "minimise": minimise, "design": final,
            "method": label, "metrics": m, "per_scene": m.get("per_scene", {}), "methods_tried": tried,
            "one_step_leaner": neighbours, "evaluations": len(cache), "validation": validation}


def _generosity(field_name: str):
    """Order of a field's values from lean to generous (methods by the cost of their unit)."""
    methods = {"norm_method": ["none", "taylor1", "taylor2", "lut", "lut_lerp", "lut_nr", "exact"],
               "power_method": ["schlick", "squaring", "lut", "lut_lerp", "exact"],
               "recip_method": ["nr", "exact"], "out_round": ["trunc", "half_up"],
               "grad_round": ["trunc", "half_up", "half_even"]}
    if field_name in methods:
        return lambda v: methods[field_name].index(v)
    return lambda v: v


FIT_MARKER = "# design found by spanfx fit"


def write_design_file(d: dict, path: Path, about: dict | None = None) -> None:
    """The fitted design as a design file: fit's marker line, what produced it (comments), the
    fields."""
    from . import provenance
    from .stream import atomic_write

    rec = provenance.record()
    lines = [FIT_MARKER, f"# spanfx {rec['version']}" + (f", commit {rec['commit']}" if rec["commit"] else "")
             + f", {rec['date']}", f"# command: {rec['command']}"]
    for k, v in (about or {}).items():
        lines.append(f"# {k}: {v}")
    for k, v in d.items():
        lines.append(f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {str(v).lower() if isinstance(v, bool) else v}")
    text = "\n".join(lines) + "\n"
    atomic_write(path, lambda f: f.write(text.encode()))
