"""Output sets: every command's output directory is replaced as a whole, or not at all.

A command writes its files into a fresh staging directory beside the target, writes the
completion record `.spanfx-output.json` last, and swaps the staging directory into place in one
step (Linux's renameat2 RENAME_EXCHANGE; elsewhere two renames, the old set kept until the new
one is in place). A killed run leaves at most a hidden staging directory, never a mixed or
half-written set under the target's name; readers that need a whole set check the record.

spanfx replaces only what it wrote: a target that exists must be empty, hold our completion
record, or hold nothing but the files this command writes (a set from before the record
existed). Anything else is refused before any work, with the entries that make it foreign.

Files get the modes the umask gives (0666 and 0777 under it), as files written directly would:
the temporary files' 0600 and the staging directory's 0700 do not survive into the set.
"""

from __future__ import annotations

import ctypes
import fnmatch
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

RECORD = ".spanfx-output.json"


class OutputError(ValueError):
    """A target that is not ours to replace (the CLI's exit 2)."""


def umask() -> int:
    """The process's umask, read without setting it where the system allows (setting it is not
    thread-safe)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except OSError:
        pass
    m = os.umask(0)
    os.umask(m)
    return m


def file_mode() -> int:
    return 0o666 & ~umask()


def dir_mode() -> int:
    return 0o777 & ~umask()


def check_target(target: str | Path, kind: str, known: tuple[str, ...] = (), option: str = "--out") -> Path:
    """Refuses a target this command may not replace (before any work): a file, or a directory
    holding entries that are neither ours nor files this command writes."""
    target = Path(target)
    if target.is_symlink() or (target.exists() and not target.is_dir()):
        raise OutputError(f"{option} {target}: exists and is not a directory (nothing was written)")
    if not target.exists():
        return target
    entries = sorted(p.name for p in target.iterdir())
    if not entries or RECORD in entries:
        return target
    foreign = [e for e in entries if not any(fnmatch.fnmatchcase(e, k) for k in known) or not (target / e).is_file()]
    if foreign:
        shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
        raise OutputError(f"{option} {target}: the directory holds files spanfx {kind} did not write ({shown}); "
                          f"give an empty or new directory (nothing was written)")
    return target


def _exchange(a: Path, b: Path) -> bool:
    """Swaps two paths atomically (renameat2 RENAME_EXCHANGE); False where the system has none."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    at_fdcwd, rename_exchange = -100, 2
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (22, 38, 95):  # EINVAL, ENOSYS, EOPNOTSUPP: a file system without exchange
        return False
    raise OSError(err, os.strerror(err), str(b))


class OutputSet:
    """with OutputSet(target, kind, known) as s: write into s.path; s.commit(provenance) at the end.
    Leaving the block without commit (an error, a signal) removes the staging directory and
    leaves the target as it was."""

    def __init__(self, target: str | Path, kind: str, known: tuple[str, ...] = (), option: str = "--out"):
        self.target = check_target(target, kind, known, option)
        self.kind, self.known = kind, known
        self.path: Path | None = None
        self.done = False

    def __enter__(self) -> "OutputSet":
        parent = self.target.parent
        parent.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.spanfx-new-", dir=parent))
        return self

    def commit(self, provenance: dict | None = None) -> None:
        """Sets the modes, writes the completion record (the kind of set, its files, and what
        produced it: provenance.record()) and swaps the set into place."""
        from . import provenance as provenance_mod

        assert self.path is not None and not self.done
        fm, dm = file_mode(), dir_mode()
        for root, dirs, files in os.walk(self.path):
            for f in files:
                os.chmod(os.path.join(root, f), fm)
            for d in dirs:
                os.chmod(os.path.join(root, d), dm)
        rec = {"kind": self.kind,
               "files": sorted(str(p.relative_to(self.path)) for p in self.path.rglob("*") if p.is_file()),
               "provenance": provenance or provenance_mod.record()}
        with open(self.path / RECORD, "w") as f:
            f.write(json.dumps(rec, indent=1) + "\n")
            f.flush()
            os.fsync(f.fileno())
        os.chmod(self.path / RECORD, fm)
        os.chmod(self.path, dm)
        # the target may have appeared since the check (another run): check again
        check_target(self.target, self.kind, self.known)
        if self.target.exists():
            if _exchange(self.path, self.target):
                shutil.rmtree(self.path, ignore_errors=True)  # the old set, now at the staging name
            else:
                old = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.spanfx-old-", dir=self.target.parent))
                os.replace(self.target, old)
                os.replace(self.path, self.target)
                shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(self.path, self.target)
        self.done = True

    def __exit__(self, *exc) -> None:
        if not self.done and self.path is not None:
            shutil.rmtree(self.path, ignore_errors=True)


def is_complete(directory: str | Path) -> bool:
    """A set's completion record is present: every file of it was written."""
    return (Path(directory) / RECORD).is_file()


def check_file_target(target: str | Path, kind: str, marker: str, option: str = "--out") -> Path:
    """Refuses, before any work, a single-file output that cannot be written or is not ours to
    replace: a directory, a file that does not begin with our marker line, a parent that is a
    file."""
    target = Path(target)
    if target.is_dir():
        raise OutputError(f"{option} {target}: is a directory; give a file name (nothing was written)")
    for parent in target.parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(f"{option} {target}: {parent} is not a directory (nothing was written)")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise OutputError(f"{option} {target}: {parent} is not writable (nothing was written)")
            break
    if target.exists() or target.is_symlink():
        if not target.is_file():
            raise OutputError(f"{option} {target}: exists and is not a regular file (nothing was written)")
        with open(target, "rb") as f:
            head = f.read(len(marker.encode()))
        if head != marker.encode():
            raise OutputError(f"{option} {target}: exists and was not written by spanfx {kind}; give a new "
                              f"file name (nothing was written)")
    return target
