"""Provenance: what produced an output set, recorded in it and shown by its reports.

The spanfx version, the git commit when run from a checkout (with "+changes" when the work
tree differs from it), the date, the command line, the scene sources with their sha256, and the
fully resolved design (its "auto" fields with the values the model derives).
"""

from __future__ import annotations

import datetime
import functools
import hashlib
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The checkout's commit (12 hex digits, "+changes" if the tracked files differ), or None
    when spanfx does not run from a git checkout."""
    if not (ROOT / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return head.stdout.strip() + ("+changes" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def command_line() -> str:
    """The command as the user typed it, `spanfx ...` for the CLI."""
    argv = sys.argv[1:]
    name = Path(sys.argv[0]).name if sys.argv else ""
    prog = "spanfx" if name in ("spanfx", "__main__.py", "-m") or name.endswith("pyharness") else name
    return " ".join([prog, *map(shlex.quote, argv)]).strip()


def scene_source(scene) -> dict:
    """A scene's source: its name, its file and the sha256 of the file, and of each mesh file it
    reads."""
    from .scene import SCENES_DIR

    out: dict = {"name": scene.name}
    path = getattr(scene, "path", None)
    if path is not None and Path(path).is_file():
        p = Path(path)
        out["file"] = str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)
        out["sha256"] = hashlib.sha256(p.read_bytes()).hexdigest()
        out["builtin"] = p.parent == SCENES_DIR
    meshes = []
    for o in getattr(scene, "objects", []):
        mp = getattr(o, "mesh", None)
        if mp and Path(mp).is_file():
            q = Path(mp)
            meshes.append({"file": str(q.relative_to(ROOT)) if q.is_relative_to(ROOT) else str(q),
                           "sha256": hashlib.sha256(q.read_bytes()).hexdigest()})
    if meshes:
        out["meshes"] = meshes
    return out


def resolved_design(d: dict) -> dict:
    """The design with every "auto" field replaced by the value the model derives, and which
    fields were "auto"."""
    from . import design as design_mod

    out = dict(d)
    auto = [k for k, f in design_mod.fields().items() if f.kind == "auto" and d.get(k) == "auto"]
    if "coord_int_bits" in auto:
        out["coord_int_bits"] = design_mod.coord_int_bits(d)
    if "depth_bits" in auto:
        out["depth_bits"] = design_mod.depth_bits(d)
    return {"design": out, "auto_fields": auto}


def record(scenes=(), design: dict | None = None) -> dict:
    """The provenance block of an output set."""
    from . import __version__

    rec = {"tool": "spanfx", "version": __version__, "commit": git_commit(),
           "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
           "command": command_line(), "python": sys.version.split()[0]}
    if scenes:
        rec["scenes"] = [scene_source(s) for s in scenes]
    if design is not None:
        rec.update(resolved_design(design))
    return rec


def markdown(rec: dict) -> list[str]:
    """Provenance as report lines (Markdown)."""
    lines = [f"- spanfx {rec['version']}" + (f", commit {rec['commit']}" if rec.get("commit") else
                                               ", not from a git checkout"),
             f"- date {rec['date']}",
             f"- command `{rec['command']}`"]
    for s in rec.get("scenes", []):
        lines.append(f"- scene {s['name']}" + (f": {s['file']} (sha256 {s['sha256'][:16]})" if "file" in s else ""))
        for m in s.get("meshes", []):
            lines.append(f"  - mesh {m['file']} (sha256 {m['sha256'][:16]})")
    if rec.get("auto_fields"):
        lines.append("- auto fields resolved: " + ", ".join(f"{k} = {rec['design'][k]}" for k in rec["auto_fields"]))
    return lines
