"""Reading input files: regular files only, every read bounded, messages that name the file.

A FIFO would make a read wait forever for a writer, and /dev/zero never ends; so an input must
be a regular file, no larger than its format allows, and is read with that bound (a file that
grows while it is read is refused, not followed). TOML is parsed with the failures tomllib can
raise turned into messages: syntax with its line, text that is not UTF-8 with its line and byte,
nesting deeper than the parser can follow.
"""

from __future__ import annotations

import errno
import os
import stat
import tomllib
from pathlib import Path

TOML_MAX_BYTES = 16 << 20      # scene, design and space files
MESH_MAX_BYTES = 1 << 30       # OBJ and PLY meshes


def _kind(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a special file"


def shown(path: str | os.PathLike) -> str:
    """A path as messages give it: shortened in the middle when very long."""
    s = str(path)
    return s if len(s) <= 120 else f"{s[:56]}...{s[-56:]} ({len(s)} characters)"


def read_regular(path: str | os.PathLike, what: str, limit: int, error=ValueError) -> bytes:
    """The bytes of a regular file of at most limit bytes; error(message) otherwise, the message
    naming the file and what it was to be."""
    name = shown(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise error(f"{name}: {what} not found") from None
    except OSError as e:
        if e.errno == errno.ENAMETOOLONG:
            longest = max((len(p) for p in Path(path).parts), default=0)
            raise error(f"{name}: file name too long for the file system ({longest} characters in one name, "
                        f"{len(str(path))} in the path; names may have 255)") from None
        raise error(f"{name}: cannot read {what}: {e.strerror or e}") from None
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{name}: cannot read {what}: {_kind(st.st_mode)}, not a regular file")
    if st.st_size > limit:
        raise error(f"{name}: {st.st_size:,} bytes, more than a {what} may have ({limit:,})")
    try:
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except OSError as e:
        raise error(f"{name}: cannot read {what}: {e.strerror or e}") from None
    if len(data) > limit:
        raise error(f"{name}: grew past {limit:,} bytes while it was read (a {what} may have {limit:,})")
    return data


def parse_toml(raw: bytes, name: str, error=ValueError) -> tuple[dict, str]:
    """The document and its text; error(message) for text that is not UTF-8, TOML syntax, or
    nesting too deep to parse."""
    import re

    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw.count(b"\n", 0, e.start) + 1
        raise error(f"{name}: line {line}: not UTF-8 text (byte {raw[e.start]:#04x})") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"at line (\d+)", str(e))
        raise error(f"{name}:{m.group(1) if m else ''}: TOML syntax error: {e}".replace(":: ", ": ")) from None
    except RecursionError:
        depth = max((len(m) for m in re.findall(r"[\[{]+", text)), default=0)
        line = next((i + 1 for i, ln in enumerate(text.splitlines()) if "[" * 64 in ln or "{" * 64 in ln), None)
        raise error(f"{name}:{line or ''}: TOML nesting too deep to parse ({depth:,} brackets in a row); "
                    f"expected at most a few levels".replace(":: ", ": ")) from None
