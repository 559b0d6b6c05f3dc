"""`make mutate`: does `make test` notice a wrong result? Each mutant of tests/mutate/mutants.toml
changes one unit of the model, the reference or the harness; the suite must fail on it.

Each worker copies the checkout (the files git tracks, and build/ so that only what a mutant
touches is rebuilt) into a directory of its own, applies one mutant at a time, and runs the
suite in the order that fails fastest: the C build and the C tests, the mutant's hint files,
then every pytest file; the first failure kills the mutant. The Python side imports the copy
(PYTHONPATH), so the mutant is what runs. Prints the kill table; exits 1 when a mutant survives,
2 when the list does not apply to the tree.

    python tests/mutate/run.py [--jobs 2] [--only WORD] [--keep]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LIST = Path(__file__).with_name("mutants.toml")


@dataclass
class Mutant:
    index: int
    unit: str
    file: str
    find: str
    replace: str
    why: str
    hint: list
    cpu: list


def cpu_flags() -> set[str]:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def load() -> list[Mutant]:
    doc = tomllib.loads(LIST.read_text())
    out = []
    for k, m in enumerate(doc["mutant"]):
        mu = Mutant(k + 1, m["unit"], m["file"], m["find"], m["replace"], m["why"], m.get("hint", []), m.get("cpu", []))
        text = (ROOT / mu.file).read_text()
        n = text.count(mu.find)
        if n != 1 or mu.find == mu.replace:
            raise SystemExit(f"{LIST}: mutant {mu.index} ({mu.why}): its text occurs {n} times in {mu.file}")
        out.append(mu)
    return out


def workspace(base: Path, j: int) -> Path:
    ws = base / f"ws{j}"
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for rel in files.decode().split("\0"):
        if not rel:
            continue
        src, dst = ROOT / rel, ws / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)
    if (ROOT / "build").is_dir():
        shutil.copytree(ROOT / "build", ws / "build", symlinks=True, dirs_exist_ok=True,
                        ignore=shutil.ignore_patterns("setuptools", "san", "fuzz*"))
    (ws / ".venv").symlink_to(ROOT / ".venv")
    return ws


def env_for(ws: Path) -> dict:
    env = dict(os.environ)
    env.pop("SPANFX_LIB", None)
    env["PYTHONPATH"] = str(ws)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def failing_test(out: str) -> str:
    m = re.search(r"^(?:FAILED|ERROR) (\S+)", out, re.M)
    return m.group(1) if m else "pytest"


def run_mutant(mu: Mutant, ws: Path, timeout: float) -> tuple[str, float]:
    """Applies the mutant in ws and runs the suite until something fails; returns what killed it
    ('' when nothing did; the failing C test and, when the mutant names hint files, the failing
    test among them, so that a mutant is seen killed by a test written from the specification as
    well as by one that reads the implementation) and the seconds it took. Restores the file."""
    path = ws / mu.file
    original = path.read_text()
    t0 = time.perf_counter()
    env = env_for(ws)
    py = str(ROOT / ".venv" / "bin" / "python")
    killers: list[str] = []
    try:
        path.write_text(original.replace(mu.find, mu.replace, 1))
        if mu.file.endswith((".c", ".h")):
            progs = sorted(p.stem for p in (ws / "tests" / "c").glob("test_*.c"))
            r = subprocess.run(["make", "-s", "lib", "build/libspanfx_nocount.so", *(f"build/{t}" for t in progs)],
                               cwd=ws, env=env, capture_output=True, text=True, timeout=timeout)
            if r.returncode != 0:
                return "BUILD FAILED (invalid mutant)", time.perf_counter() - t0
            for t in progs:  # as `make ctest` runs them; a crash kills the mutant too
                r = subprocess.run([f"./build/{t}"], cwd=ws, env=env, capture_output=True, text=True, timeout=timeout)
                if r.returncode != 0:
                    killers.append(f"tests/c/{t}.c" + (f" (signal {-r.returncode})" if r.returncode < 0 else ""))
                    break
        stages = [list(mu.hint)] if mu.hint else []
        if not killers:
            stages.append(["tests"])
        for files in stages:
            r = subprocess.run([py, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-rfE", *files], cwd=ws,
                               env=env, capture_output=True, text=True, timeout=timeout)
            if r.returncode != 0:
                killers.append(failing_test(r.stdout + r.stderr))
                break
        return "; ".join(killers), time.perf_counter() - t0
    except subprocess.TimeoutExpired:
        return "; ".join(killers) or "TIMEOUT", time.perf_counter() - t0
    finally:
        path.write_text(original)
        if mu.file.endswith((".c", ".h")):
            now = time.time()
            os.utime(path, (now, now))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog="example: make mutate")
    ap.add_argument("--jobs", type=int, default=2, help="workers, each with its own copy of the tree (default 2)")
    ap.add_argument("--only", help="only mutants whose unit or file contains this, or these numbers (3,17,20)")
    ap.add_argument("--timeout", type=float, default=1800, help="seconds per stage of one mutant")
    ap.add_argument("--keep", action="store_true", help="keep the workspaces")
    a = ap.parse_args(argv)
    mutants = load()
    if a.only and re.fullmatch(r"[0-9,]+", a.only):
        wanted = {int(k) for k in a.only.split(",") if k}
        mutants = [m for m in mutants if m.index in wanted]
    elif a.only:
        mutants = [m for m in mutants if a.only in m.unit or a.only in m.file]
    flags = cpu_flags()
    not_run = [m for m in mutants if not set(m.cpu) <= flags]
    mutants = [m for m in mutants if set(m.cpu) <= flags]
    for mu in not_run:
        print(f"  {mu.index:2d} {mu.unit:10s}  not run: the processor lacks {', '.join(sorted(set(mu.cpu) - flags))} "
              f"({mu.why})", flush=True)
    if not mutants:
        print("spanfx mutate: no mutant this processor can run")
        return 1
    base = Path(tempfile.mkdtemp(prefix="spanfx-mutate-"))
    jobs = max(1, min(a.jobs, len(mutants)))
    print(f"spanfx mutate: {len(mutants)} mutants, {jobs} workers in {base}", flush=True)
    free = [workspace(base, j) for j in range(jobs)]
    lock = threading.Lock()
    results: dict[int, tuple[str, float]] = {}

    def one(mu: Mutant):
        with lock:
            ws = free.pop()
        try:
            res = run_mutant(mu, ws, a.timeout)
        finally:
            with lock:
                free.append(ws)
        results[mu.index] = res
        killed, sec = res
        print(f"  {mu.index:2d} {mu.unit:10s} {sec:5.0f} s  {mu.why}: {'killed by ' + killed if killed else 'SURVIVED'}",
              flush=True)

    t0 = time.perf_counter()
    with ThreadPoolExecutor(jobs) as pool:
        list(pool.map(one, mutants))
    rows = ["| # | unit | file | mutant | killed by | s |", "|---|---|---|---|---|---|"]
    for mu in mutants:
        killed, sec = results[mu.index]
        rows.append(f"| {mu.index} | {mu.unit} | {mu.file} | {mu.why} | {killed or '**survived**'} | {sec:.0f} |")
    n_killed = sum(1 for mu in mutants if results[mu.index][0] and not results[mu.index][0].startswith(
        ("BUILD", "TIMEOUT")))
    print("\n" + "\n".join(rows))
    units = sorted({mu.unit for mu in mutants})
    print(f"\nspanfx mutate: {n_killed} of {len(mutants)} mutants killed, over {len(units)} units "
          f"({', '.join(units)}), in {time.perf_counter() - t0:.0f} s"
          + (f"; {len(not_run)} not run on this processor" if not_run else ""))
    if not a.keep:
        shutil.rmtree(base, ignore_errors=True)
    return 0 if n_killed == len(mutants) else 1


if __name__ == "__main__":
    sys.exit(main())
