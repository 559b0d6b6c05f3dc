"""Design points: every width, method and rounding choice of the modelled chip.

The fields, their ranges and meanings come from the C library's field table (rtl_model/
design.c), so there is one description of the design point. In Python a design point is a
plain dict {field: value}: ints, bools, floats, and enum fields as their names (for example
out_round = "trunc"); a field the model can derive (kind "auto", stored as 0 in C) is an
int or "auto". Plain dicts travel to sweep workers as they are.

A design file is TOML with any subset of the fields at top level; unknown fields, wrong types
and out-of-range values are errors naming the file and the field.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from . import native

KINDS = {0: "int", 1: "bool", 2: "enum", 3: "real", 4: "auto"}


class DesignError(ValueError):
    """A bad design point or design file; the message names the file and field."""


@dataclass(frozen=True)
class Field:
    name: str
    kind: str
    min: float
    max: float
    choices: tuple[str, ...] | None  # enum names, or allowed ints
    doc: str


@lru_cache(maxsize=1)
def fields() -> dict[str, Field]:
    L = native.lib()
    out = {}
    for i in range(L.spanfx_design_field_count()):
        name, choices, doc = ctypes.c_char_p(), ctypes.c_char_p(), ctypes.c_char_p()
        kind, lo, hi = ctypes.c_int(), ctypes.c_double(), ctypes.c_double()
        L.spanfx_design_field_info(i, ctypes.byref(name), ctypes.byref(kind), ctypes.byref(lo), ctypes.byref(hi),
                                   ctypes.byref(choices), ctypes.byref(doc))
        ch = tuple(choices.value.decode().split(",")) if choices.value else None
        f = Field(name.value.decode(), KINDS[kind.value], lo.value, hi.value, ch, doc.value.decode())
        out[f.name] = f
    return out


def _from_c(f: Field, v: float):
    if f.kind == "real":
        return float(v)
    if f.kind == "bool":
        return bool(v)
    if f.kind == "enum":
        return f.choices[int(v)]
    if f.kind == "auto" and v == 0:
        return "auto"
    return int(v)


def _show(v) -> str:
    """A value as a design file spells it: true/false, "text", numbers as they are."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, dict):
        return "a table"
    return repr(v)


def _to_c(f: Field, v, where: str) -> float:
    if f.name == "out_round" and v == "half_even":
        raise DesignError(f'{where}: out_round = "half_even" draws the same codes as "half_up" at every output '
                          f'width (codes are round(v (2^n - 1)); the only tie, v = 1/2, goes to the even code '
                          f'2^(n-1) either way: docs/design.md); write "half_up"')
    if f.kind == "enum":
        if not isinstance(v, str) or v not in f.choices:
            raise DesignError(f"{where}: {f.name} = {_show(v)}; expected one of {', '.join(f.choices)}")
        return float(f.choices.index(v))
    if f.kind == "bool":
        if not isinstance(v, bool):
            raise DesignError(f"{where}: {f.name} = {_show(v)}; expected true or false")
        return float(v)
    if f.kind == "auto" and v == "auto":
        return 0.0
    if f.kind in ("int", "auto"):
        if isinstance(v, bool) or not isinstance(v, int):
            if f.kind == "auto":
                raise DesignError(f"{where}: {f.name} = {_show(v)}; expected \"auto\" or an integer in "
                                  f"[{f.min:g}, {f.max:g}]")
            raise DesignError(f"{where}: {f.name} = {_show(v)}; expected an integer in [{f.min:g}, {f.max:g}]")
        if f.choices and str(v) not in f.choices:
            raise DesignError(f"{where}: {f.name} = {v}; expected one of {', '.join(f.choices)}")
    if f.kind == "real":
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise DesignError(f"{where}: {f.name} = {_show(v)}; expected a finite number in [{f.min:g}, {f.max:g}]")
    if not (f.min <= v <= f.max):
        raise DesignError(f"{where}: {f.name} = {v}; out of range [{f.min:g}, {f.max:g}] ({f.doc})")
    return float(v)


def default() -> dict:
    L = native.lib()
    buf = ctypes.create_string_buffer(L.spanfx_design_size())
    L.spanfx_design_default(buf)
    return from_struct(buf)


# A sweep row converts its design between dict and struct a few times: each conversion is
# dozens of calls into the library, so both are kept by what they were made from (a valid
# design's struct by its fields, values and their types: True and 1 are one key to a dict, and
# only one of them is a valid bool).
_MEMO_ENTRIES = 512
_to_struct_memo: dict = {}
_from_struct_memo: dict = {}


def memo_put(memo: dict, key, value, entries: int = _MEMO_ENTRIES) -> None:
    """memo[key] = value, the oldest entry dropped first where the memo holds `entries`."""
    if len(memo) >= entries:
        memo.pop(next(iter(memo)))
    memo[key] = value


def from_struct(buf) -> dict:
    key = bytes(buf)
    hit = _from_struct_memo.get(key)
    if hit is None:
        hit = _from_struct(buf)
        memo_put(_from_struct_memo, key, hit)
    return dict(hit)


def _from_struct(buf) -> dict:
    L = native.lib()
    out = {}
    val = ctypes.c_double()
    err = native.errbuf()
    for name, f in fields().items():
        native.check(L.spanfx_design_get(buf, name.encode(), ctypes.byref(val), err, len(err)), err, "design")
        out[name] = _from_c(f, val.value)
    return out


def to_struct(design: dict, where: str = "design"):
    """Packs a full or partial design dict (missing fields take defaults) into the C struct and
    validates the whole point. Returns the ctypes buffer, the caller's own."""
    try:
        key = tuple((k, type(v), v) for k, v in design.items())
        hit = _to_struct_memo.get(key)
    except TypeError:  # a value no key can hold (a table): refused below
        key = hit = None
    if hit is None:
        buf = _to_struct(design, where)
        if key is not None:
            memo_put(_to_struct_memo, key, bytes(buf))
        return buf
    return ctypes.create_string_buffer(hit, len(hit))


def _to_struct(design: dict, where: str) -> ctypes.Array:
    L = native.lib()
    table = fields()
    buf = ctypes.create_string_buffer(L.spanfx_design_size())
    L.spanfx_design_default(buf)
    err = native.errbuf()
    for name, v in design.items():
        if name not in table:
            raise DesignError(f"{where}: unknown design field '{name}'{did_you_mean(name)}; known fields: {', '.join(table)}")
        native.check(L.spanfx_design_set(buf, name.encode(), _to_c(table[name], v, where), err, len(err)), err, where)
    if L.spanfx_design_validate(buf, err, len(err)) != 0:
        raise DesignError(f"{where}: {err.value.decode()}")
    return buf


def reference_struct(design: dict, **changes):
    """The C struct of a valid design with `changes` made for the reference alone (csrc/reference.c
    reads the frame, the subpixel bits, depth and shading choices and `interp`, none of the
    datapath's widths): each changed field's range is checked, the combinations of the model's
    datapath are not, so that an affine design too narrow for a divider still has its
    perspective-correct reference."""
    L = native.lib()
    table = fields()
    buf = to_struct(design)
    err = native.errbuf()
    for name, v in changes.items():
        native.check(L.spanfx_design_set(buf, name.encode(), _to_c(table[name], v, "reference"), err, len(err)), err,
                     "reference")
    return buf


def resolve(*overrides: dict, where: str = "design") -> dict:
    """Default design point updated by each override in turn, validated."""
    d = default()
    for o in overrides:
        d.update(o)
    return from_struct(to_struct(d, where))


def coord_int_bits(design: dict) -> int:
    """The integer bits of screen positions of a design point, "auto" resolved by the model
    (rtl_model/design.h: the least the resolution allows)."""
    return int(native.lib().spanfx_coord_int_bits(to_struct(design)))


def depth_bits(design: dict) -> int:
    """The z-buffer bits of a design point, "auto" resolved by the model (rtl_model/design.h)."""
    return int(native.lib().spanfx_depth_bits(to_struct(design)))


def effective(design: dict, frame_known: bool = True) -> dict:
    """A resolved design with its "auto" fields replaced by the values the model derives, so that
    two spellings of one chip compare equal. coord_int_bits follows the frame, so it is derived
    only when the design's width and height are the frame's (frame_known)."""
    out = dict(design)
    out["depth_bits"] = depth_bits(design)
    if frame_known:
        out["coord_int_bits"] = coord_int_bits(design)
    return out


def did_you_mean(name: str) -> str:
    """ (did you mean 'x'?) for the design field nearest a misspelt one, or nothing."""
    import difflib

    near = difflib.get_close_matches(str(name), list(fields()), n=1, cutoff=0.6)
    return f" (did you mean '{near[0]}'?)" if near else ""


def load_file(path: str | Path) -> dict:
    """Reads a design file (TOML, fields at top level) into an override dict, checked."""
    from .inputs import TOML_MAX_BYTES, parse_toml, read_regular, shown

    path = Path(path)
    raw = read_regular(path, "design file", TOML_MAX_BYTES, DesignError)
    doc, _ = parse_toml(raw, shown(path), DesignError)
    table = fields()
    for k, v in doc.items():
        if k not in table:
            raise DesignError(f"{path}: unknown design field '{k}'{did_you_mean(k)}; known fields: {', '.join(table)}")
        _to_c(table[k], v, str(path))
    # the combinations are checked here on the smallest frame and again, with this file's name,
    # on the frame the design renders (render.resolve_design): a file is not judged by a default
    # frame it will never draw
    to_struct({"width": 1, "height": 1, **doc}, str(path))
    return DesignFile(doc, source=shown(path))


class DesignFile(dict):
    """A design file's fields, with the file's name for messages about them."""

    def __init__(self, doc: dict, source: str):
        super().__init__(doc)
        self.source = source
