"""Golden test vectors: `spanfx vectors` and the committed golden set (docs/vectors.md).

The C library runs the model with a trace and writes one $readmemh file per unit boundary and
per unit-level test; this module adds manifest.json (format version, design point, scene, seed,
level, and for every file its layout, record count and sha256) and makes the directory appear
atomically: everything is written under a temporary name beside the target and renamed when
complete, so a killed run never leaves a directory that looks complete.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import tomllib
from pathlib import Path

import numpy as np

from . import __version__
from . import design as design_mod
from . import metrics, native, provenance
from .geometry import guard_band, screen_primitives
from .render import resolve_design
from .scene import load_scene
from .stream import quantise

FORMAT_VERSION = 2
DEFAULT_SEED = 1
GOLDEN_DIR = Path(__file__).resolve().parent.parent / "vectors"
GOLDEN_LIST = GOLDEN_DIR / "golden.toml"


def layouts(design: dict) -> list[dict]:
    """Every vector file's layout under design: file, unit, description, bits, fields."""
    L = native.lib()
    ds = design_mod.to_struct(design)
    out = []
    for which in range(L.spanfx_vector_file_count()):
        file, unit, desc = ctypes.c_char_p(), ctypes.c_char_p(), ctypes.c_char_p()
        nf, bits, digits = ctypes.c_int(), ctypes.c_int(), ctypes.c_int()
        L.spanfx_vector_file_info(ds, which, ctypes.byref(file), ctypes.byref(unit), ctypes.byref(desc),
                                  ctypes.byref(nf), ctypes.byref(bits), ctypes.byref(digits))
        fields = []
        for i in range(nf.value):
            name, fb, sg = ctypes.c_char_p(), ctypes.c_int(), ctypes.c_int()
            q = ctypes.create_string_buffer(32)
            L.spanfx_vector_field_info(ds, which, i, ctypes.byref(name), ctypes.byref(fb), ctypes.byref(sg), q, 32)
            fields.append({"name": name.value.decode(), "bits": fb.value, "signed": bool(sg.value),
                           "q": q.value.decode()})
        out.append({"file": file.value.decode(), "unit": unit.value.decode(), "description": desc.value.decode(),
                    "record_bits": bits.value, "hex_digits": digits.value, "fields": fields})
    return out


def write(scene_ref: str, overrides: dict | None, out: str | Path, width: int | None = None,
          height: int | None = None, seed: int = DEFAULT_SEED, level: int = 1) -> dict:
    """Writes the vector directory `out` for a scene and design, as one output set (outset.py);
    returns the manifest."""
    from .outset import OutputSet

    scene = load_scene(scene_ref)
    outset = OutputSet(out, "vectors", vector_files())  # refuses a foreign directory before any work
    d = resolve_design(scene, overrides, width, height)
    ds = design_mod.to_struct(d)
    prims = screen_primitives(scene, d["width"], d["height"], guard_band(d), d["interp"])
    stream = quantise(d, prims, ds)
    shin = np.ascontiguousarray(np.unique(stream.mat_shininess) if stream.mat_shininess.size else
                                np.array([8, 32, 128]), np.int32)
    with outset as o:
        tmp = o.path
        err = native.errbuf()
        native.check(native.lib().spanfx_vectors_write(ds, stream.c_view(), str(tmp).encode(), seed, level,
                                                       native.ptr(shin), shin.size, err, len(err)), err, "vectors")
        dp = metrics.datapaths(ds, stream)
        chip = {"color_channels": dp["color_channels"]["channels"], "depth": dp["depth"]["present"]}
        files = {}
        for lay in layouts(d):
            data = (tmp / lay["file"]).read_bytes()
            files[lay["file"]] = {
                "unit": lay["unit"], "description": lay["description"],
                "records": data.count(b"\n"), "record_bits": lay["record_bits"], "hex_digits": lay["hex_digits"],
                "sha256": hashlib.sha256(data).hexdigest(), "fields": lay["fields"],
            }
        resolved = provenance.resolved_design(d)
        manifest = {
            "format_version": FORMAT_VERSION,
            "generator": f"spanfx {__version__}",
            "scene": {"name": scene.name,
                      "source": scene_ref if Path(scene_ref).suffix == ".toml" else scene.name,
                      "width": d["width"], "height": d["height"], "primitives": stream.n_prims},
            "seed": seed,
            "level": level,
            "design": d,
            "design_resolved": {k: resolved["design"][k] for k in resolved["auto_fields"]},
            "chip": chip,
            "files": files,
        }
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
        o.commit(provenance.record([scene], d))
    return manifest


def check_out(out) -> None:
    """Refuses an output directory spanfx may not replace, before any work."""
    from .outset import check_target

    check_target(out, "vectors", vector_files())


def vector_files() -> tuple[str, ...]:
    """Every file a vector directory may hold: what an older set without a completion record
    may be replaced for."""
    return tuple(lay["file"] for lay in layouts(design_mod.default())) + ("manifest.json",)


def golden_list() -> list[dict]:
    """The committed golden set: vectors/golden.toml, one [[set]] per (scene, design)."""
    doc = tomllib.loads(GOLDEN_LIST.read_text())
    sets = doc.get("set", [])
    allowed = {"name", "scene", "design", "width", "height", "seed", "why"}
    for s in sets:
        unknown = set(s) - allowed
        if unknown:
            raise ValueError(f"{GOLDEN_LIST}: set {s.get('name')}: unknown keys {sorted(unknown)}")
    return sets


def write_golden(root: Path = GOLDEN_DIR) -> list[str]:
    names = []
    for s in golden_list():
        write(s["scene"], s.get("design", {}), root / s["name"], s.get("width"), s.get("height"),
              s.get("seed", DEFAULT_SEED))
        names.append(s["name"])
    return names
