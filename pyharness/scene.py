"""Scene files for the spanfx harness.

A scene is a TOML file with exactly these tables and keys (all others are
errors)::

    description = "..."                # optional, default ""
    [image]                            # required
    width = 1280                       # required, integer > 0
    height = 720                       # required, integer > 0
    [camera]                           # required
    position = [0, 3, 8]               # required
    target = [0, 1, 0]                 # required
    up = [0, 1, 0]                     # default [0, 1, 0]
    projection = "perspective"         # perspective (default) | orthographic
    fov_deg = 40                       # perspective: vertical field of view, default 45, 0 < fov < 180
    ortho_height = 4.0                 # orthographic (required, forbidden otherwise): view height, world units, > 0
    near = 0.1                         # default 0.1, > 0
    far = 100                          # default 100, > near
    viewer = "infinite"                # infinite (V = +z in eye space) | local (V toward the eye per point;
                                       # perspective only)
    [ambient]                          # optional
    color = [0.1, 0.1, 0.1]            # ambient light, default [0, 0, 0]
    [[lights]]                         # at least one, at most 4
    type = "directional"               # directional (default) | point
    direction = [-0.5, -1, -0.6]       # directional: the way the light travels, world space; default [0, 0, -1]
    position = [2, 4, 3]               # point: position, world space (required for point, forbidden otherwise)
    color = [1, 1, 1]                  # default [1, 1, 1]
    intensity = 1.0                    # default 1.0, >= 0
    [[materials]]                      # optional, any number
    name = "porcelain"                 # required, unique
    ambient = [0.2, 0.25, 0.8]         # default [0.2, 0.2, 0.2]
    diffuse = [0.2, 0.3, 0.85]         # default [0.8, 0.8, 0.8]
    specular = [0.5, 0.5, 0.5]         # default [0, 0, 0]
    shininess = 32                     # default 32, 1 .. 2048 (the specular power unit's exponents)
    [[objects]]                        # at least one
    mesh = "../data/meshes/teapot.obj" # exactly one of mesh / shape; an OBJ or (suffix .ply) PLY file
    shape = "sphere"                   # a key of SHAPES: "sphere" (segments, rings, radius), "quad"
                                       # (size, tilt_deg), "icosphere" (subdivisions, radius), "torus"
                                       # (major, minor, segments, rings), "cylinder" (segments, radius,
                                       # height, caps), "cube" (size), "quad_grid" (nx, ny, size,
                                       # jitter, seed, tilt_deg)
    shape_args = { segments = 12 }     # only with shape; defaults in SHAPES, integer ranges in
                                       # SHAPE_INT_RANGES (sphere: segments 3 .. 1024, rings 2 .. 512)
    material = "porcelain"             # name of a [[materials]] entry, default: "default"
    translate = [0, 0, 0]              # default [0, 0, 0]
    rotate_deg = [0, 30, 0]            # Euler degrees, applied X then Y then Z; default 0
    scale = 1.0                        # number or 3 numbers, non-zero; default 1
    shading = "gouraud"                # flat | gouraud | phong, default gouraud
    normals = "area"                   # area | angle | average | file, default area
    crease_deg = 30                    # default none; 0 .. 180: computed normals per smoothing group,
                                       # edges whose faces meet at more than this stay sharp
    keep_polygons = false              # default false (polygons are fan-triangulated)

Colours are non-negative; every number must be finite and at most 1e12 in magnitude (scale
factors at least 1e-12).  Mesh files are read and checked when the scene is loaded, so a bad
mesh is reported with the object's key and the mesh's own ``FILE:LINE``.

Mesh references: ``mesh = "some/path.obj"`` is relative to the directory of the
scene file (absolute paths are allowed); ``mesh = "builtin:NAME"`` names the
mesh ``pyharness/data/meshes/NAME.obj`` (or ``NAME.ply``) shipped with the harness.  The built-in
scenes use the relative form ``../data/meshes/teapot.obj``.  The loaded
:class:`Object` carries the resolved absolute path in ``mesh``.

The material named ``"default"`` always exists (the defaults above) unless a
scene defines its own material of that name.

Errors raise :class:`SceneError` with a message ``FILE:LINE: KEY: what was expected``: the
line of the key in the file, or of its table when the key is missing (``FILE: KEY: ...`` where
there is no line: a missing top-level table, and the count of a 3-vector).  The complete
format, with the geometry stage, is in docs/scenes.md.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from functools import lru_cache
from os import PathLike
from pathlib import Path
from typing import Any

from .inputs import TOML_MAX_BYTES, parse_toml, read_regular, shown
from .mesh import MESH_SUFFIXES, Mesh, cube, cylinder, icosphere, load_mesh, quad, quad_grid, torus, uv_sphere

__all__ = [
    "SceneError",
    "Camera",
    "Light",
    "Material",
    "Object",
    "Scene",
    "load_scene",
    "builtin_scenes",
    "object_mesh",
    "SCENES_DIR",
    "MESHES_DIR",
    "SHADINGS",
    "NORMAL_SOURCES",
    "SHAPES",
]

SCENES_DIR = Path(__file__).parent / "scenes"
MESHES_DIR = Path(__file__).parent / "data" / "meshes"

SHADINGS = ("flat", "gouraud", "phong")
LIGHT_TYPES = ("directional", "point")
MAX_LIGHTS = 4
MAX_SHININESS = 2048  # the specular power unit's exponent range (pyharness.stream.MAX_SHININESS)
MAX_SPHERE = {"segments": 1024, "rings": 512}
MAX_MAGNITUDE = 1e12  # any number of a scene; beyond it products overflow or lose all precision
MIN_SCALE = 1e-12
# what a missing required key should have been
_REQUIRED_HINTS = {
    "image": "expected an [image] table with width and height",
    "camera": "expected a [camera] table with position and target",
    "lights": "expected at least one [[lights]] entry",
    "objects": "expected at least one [[objects]] entry",
}
VIEWERS = ("infinite", "local")
PROJECTIONS = ("perspective", "orthographic")
NORMAL_SOURCES = ("area", "angle", "average", "file")
SHAPES: dict[str, dict[str, tuple[type, Any]]] = {
    # arg name -> (type, default); the generators are in pyharness.mesh
    "sphere": {"segments": (int, 32), "rings": (int, 16), "radius": (float, 1.0)},
    "quad": {"size": (float, 2.0), "tilt_deg": (float, 0.0)},
    "icosphere": {"subdivisions": (int, 2), "radius": (float, 1.0)},
    "torus": {"major": (float, 1.0), "minor": (float, 0.35), "segments": (int, 32), "rings": (int, 16)},
    "cylinder": {"segments": (int, 32), "radius": (float, 1.0), "height": (float, 2.0), "caps": (bool, True)},
    "cube": {"size": (float, 2.0)},
    "quad_grid": {"nx": (int, 8), "ny": (int, 8), "size": (float, 2.0), "jitter": (float, 0.0), "seed": (int, 0),
                  "tilt_deg": (float, 0.0), "aspect": (float, 1.0), "checker_deg": (float, 0.0)},
}
# integer arguments: (lowest, highest); float arguments not listed here are positive numbers
SHAPE_INT_RANGES: dict[tuple[str, str], tuple[int, int]] = {
    ("sphere", "segments"): (3, MAX_SPHERE["segments"]),
    ("sphere", "rings"): (2, MAX_SPHERE["rings"]),
    ("icosphere", "subdivisions"): (0, 7),
    ("torus", "segments"): (3, 1024),
    ("torus", "rings"): (3, 512),
    ("cylinder", "segments"): (3, 1024),
    ("quad_grid", "nx"): (1, 1024),
    ("quad_grid", "ny"): (1, 1024),
    ("quad_grid", "seed"): (0, 2**63 - 1),
}
# float arguments with a closed or open range: (low, high, open) -- open: strictly between
SHAPE_FLOAT_RANGES: dict[str, tuple[float, float, bool]] = {
    "tilt_deg": (-90.0, 90.0, True),
    "checker_deg": (-90.0, 90.0, True),
    "jitter": (0.0, 0.45, False),
}
MAX_CREASE = 180.0


class SceneError(ValueError):
    """A scene file is invalid; the message names the file and the key."""


Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Camera:
    position: Vec3
    target: Vec3
    up: Vec3 = (0.0, 1.0, 0.0)
    fov_deg: float = 45.0
    near: float = 0.1
    far: float = 100.0
    viewer: str = "infinite"  # "infinite": V = (0, 0, 1) everywhere; "local": V toward the eye per point
    projection: str = "perspective"  # "perspective" (fov_deg) | "orthographic" (ortho_height)
    ortho_height: float | None = None  # orthographic: world units from the bottom to the top of the view


@dataclass(frozen=True)
class Light:
    """A directional light (``direction``: the way the light travels, world space) or a point
    light (``position``, world space; no attenuation)."""

    direction: Vec3 = (0.0, 0.0, -1.0)
    color: Vec3 = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    type: str = "directional"
    position: Vec3 | None = None


@dataclass(frozen=True)
class Material:
    ambient: Vec3 = (0.2, 0.2, 0.2)
    diffuse: Vec3 = (0.8, 0.8, 0.8)
    specular: Vec3 = (0.0, 0.0, 0.0)
    shininess: float = 32.0


DEFAULT_MATERIAL = Material()


@dataclass
class Object:
    mesh: str | None = None  # resolved absolute path of an OBJ or PLY file
    shape: str | None = None  # a key of SHAPES
    shape_args: dict = field(default_factory=dict)
    translate: Vec3 = (0.0, 0.0, 0.0)
    rotate_deg: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    shading: str = "gouraud"
    normals: str = "area"
    keep_polygons: bool = False
    material: Material = DEFAULT_MATERIAL
    crease_deg: float | None = None  # None: one smooth normal per position; else split along sharper edges


@dataclass
class Scene:
    name: str
    path: Path | None
    width: int
    height: int
    camera: Camera
    ambient_light: Vec3
    lights: list[Light]
    objects: list[Object]
    description: str = ""


# ----------------------------------------------------------------------------
# validation helpers
# ----------------------------------------------------------------------------


class _Ctx:
    def __init__(self, fname: str, lines: "_Lines | None" = None):
        self.fname = fname
        self.lines = lines

    def where(self, key: str) -> str:
        """``FILE:LINE`` of a key (the line of the key, else of its table), or ``FILE``."""
        line = self.lines.find(key) if (self.lines is not None and key) else None
        return f"{self.fname}:{line}" if line else self.fname

    def err(self, key: str, msg: str, line: bool = True) -> SceneError:
        return SceneError(f"{self.where(key) if line else self.fname}: {key}: {msg}")

    # -- structure
    def table(self, value: Any, key: str) -> dict:
        if not isinstance(value, dict):
            raise self.err(key, f"expected a table, got {_tname(value)}")
        return value

    def keys(self, tbl: dict, key: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> None:
        for k in tbl:
            if k not in allowed:
                where = f"{key}.{k}" if key else k
                raise self.err(where, f"unknown key (allowed keys: {', '.join(allowed)})")
        for k in required:
            if k not in tbl:
                where = f"{key}.{k}" if key else k
                hint = _REQUIRED_HINTS.get(where)
                raise self.err(where, "missing required key" + (f" ({hint})" if hint else ""))

    def array_of_tables(self, value: Any, key: str) -> list[dict]:
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.err(key, f"expected an array of tables ([[{key}]]), got {_tname(value)}")
        return value

    # -- scalars
    def number(self, value: Any, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.err(key, f"expected a number, got {_tname(value)}")
        v = float(value)
        if not math.isfinite(v):
            raise self.err(key, f"expected a finite number, got {value}")
        if abs(v) > MAX_MAGNITUDE:
            raise self.err(key, f"expected a number of magnitude at most {MAX_MAGNITUDE:g}, got {value}")
        return v

    def integer(self, value: Any, key: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.err(key, f"expected an integer, got {_tname(value)}")
        return int(value)

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str):
            raise self.err(key, f"expected a string, got {_tname(value)}")
        return value

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.err(key, f"expected true or false, got {_tname(value)}")
        return value

    def enum(self, value: Any, key: str, choices: tuple[str, ...]) -> str:
        s = self.string(value, key)
        if s not in choices:
            raise self.err(key, f"expected one of {', '.join(repr(c) for c in choices)}, got {s!r}")
        return s

    def vec3(self, value: Any, key: str) -> Vec3:
        if not isinstance(value, list):
            raise self.err(key, f"expected 3 numbers, got {_tname(value)}")
        if len(value) != 3:  # (this message keeps the FILE: KEY: form without the line)
            raise self.err(key, f"expected 3 numbers, got {len(value)}", line=False)
        return tuple(self.number(v, f"{key}[{i}]") for i, v in enumerate(value))  # type: ignore[return-value]

    def color(self, value: Any, key: str) -> Vec3:
        c = self.vec3(value, key)
        if min(c) < 0:
            raise self.err(key, f"expected non-negative colour components, got {list(c)}")
        return c

    def positive(self, value: Any, key: str) -> float:
        v = self.number(value, key)
        if v <= 0:
            raise self.err(key, f"expected a positive number, got {value}")
        return v


def _tname(value: Any) -> str:
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, int):
        return f"integer {value}"
    if isinstance(value, float):
        return f"float {value}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _norm(v: Vec3) -> float:
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def _unit3(v: Vec3) -> Vec3:
    m = max(abs(c) for c in v)
    w = tuple(c / m for c in v)
    n = _norm(w)
    return (w[0] / n, w[1] / n, w[2] / n)


# ----------------------------------------------------------------------------
# where each key is written (for line numbers in messages)
# ----------------------------------------------------------------------------


def _split_dotted(s: str) -> list[str]:
    """TOML dotted key -> parts (bare or quoted)."""
    parts, cur, i, n = [], "", 0, len(s)
    while i < n:
        ch = s[i]
        if ch in "\"'":
            j = s.find(ch, i + 1)
            if j < 0:
                j = n
            cur += s[i + 1:j]
            i = j + 1
        elif ch == ".":
            parts.append(cur.strip())
            cur = ""
            i += 1
        else:
            cur += ch
            i += 1
    parts.append(cur.strip())
    return [p for p in parts]


class _Lines:
    """The line (1-based) on which each table and key of a TOML text is written.

    Paths are written like the keys of the messages: ``image.width``, ``lights[1]``,
    ``objects[0].shape_args``.  A light scanner, not a parser: it runs only on text that
    tomllib has accepted, so it tracks strings, comments and brackets and nothing more.
    """

    def __init__(self, text: str):
        self.at: dict[str, int] = {}
        self._arrays: dict[str, int] = {}
        table = ""
        depth = 0  # inside a multi-line array or inline table
        ml: str | None = None  # inside a multi-line string: its delimiter
        for lineno, line in enumerate(text.splitlines(), start=1):
            i = 0
            if ml is None and depth == 0:
                s = line.strip()
                if s.startswith("["):
                    double = s.startswith("[[")
                    end = s.find("]]") if double else s.find("]")
                    name = s[2:end] if double else s[1:end]
                    table = self._header(_split_dotted(name), double)
                    self.at.setdefault(table, lineno)
                    continue
                eq = self._key_end(line)
                if eq is not None:
                    parts = _split_dotted(line[:eq])
                    path = table
                    for p in parts:
                        path = f"{path}.{p}" if path else p
                        self.at.setdefault(path, lineno)
                    i = eq + 1
            depth, ml = self._scan(line, i, depth, ml)

    def _header(self, parts: list[str], array: bool) -> str:
        path, plain = "", ""
        for k, p in enumerate(parts):
            plain = f"{plain}.{p}" if plain else p
            path = f"{path}.{p}" if path else p
            last = k == len(parts) - 1
            if last and array:
                self._arrays[plain] = self._arrays.get(plain, 0) + 1
                path += f"[{self._arrays[plain] - 1}]"
            elif plain in self._arrays:
                path += f"[{self._arrays[plain] - 1}]"
        return path

    @staticmethod
    def _key_end(line: str) -> int | None:
        """Index of the '=' that ends the key of a key/value line, or None."""
        q = None
        for i, ch in enumerate(line):
            if q:
                if ch == q:
                    q = None
            elif ch in "\"'":
                q = ch
            elif ch == "#":
                return None
            elif ch == "=":
                return i if line[:i].strip() else None
        return None

    @staticmethod
    def _scan(line: str, i: int, depth: int, ml: str | None) -> tuple[int, str | None]:
        n = len(line)
        while i < n:
            if ml is not None:
                j = line.find(ml, i)
                if j < 0:
                    return depth, ml
                i, ml = j + 3, None
                continue
            ch = line[i]
            if ch == "#":
                break
            if line.startswith('"""', i) or line.startswith("'''", i):
                ml = line[i:i + 3]
                i += 3
                continue
            if ch == '"':
                i += 1
                while i < n and line[i] != '"':
                    i += 2 if line[i] == "\\" else 1
                i += 1
                continue
            if ch == "'":
                j = line.find("'", i + 1)
                i = n if j < 0 else j + 1
                continue
            if ch in "[{":
                depth += 1
            elif ch in "]}":
                depth = max(0, depth - 1)
            i += 1
        return depth, ml

    def find(self, key: str) -> int | None:
        """The line of ``key`` or, failing that, of the nearest enclosing key or table."""
        k = key
        while k:
            if k in self.at:
                return self.at[k]
            if k.endswith("]") and "[" in k:
                k = k[: k.rindex("[")]
            elif "." in k:
                k = k[: k.rindex(".")]
            else:
                return None
        return None


# ----------------------------------------------------------------------------
# loading
# ----------------------------------------------------------------------------

_TOP_KEYS = ("description", "image", "camera", "ambient", "lights", "materials", "objects")
_IMAGE_KEYS = ("width", "height")
_CAMERA_KEYS = ("position", "target", "up", "fov_deg", "near", "far", "viewer", "projection", "ortho_height")
_AMBIENT_KEYS = ("color",)
_LIGHT_KEYS = ("direction", "color", "intensity", "type", "position")
_MATERIAL_KEYS = ("name", "ambient", "diffuse", "specular", "shininess")
_OBJECT_KEYS = (
    "mesh",
    "shape",
    "shape_args",
    "material",
    "translate",
    "rotate_deg",
    "scale",
    "shading",
    "normals",
    "keep_polygons",
    "crease_deg",
)


def _resolve(name_or_path: str | PathLike) -> tuple[Path, str, str]:
    """-> (path, name, display file name)."""
    if isinstance(name_or_path, PathLike):
        p = Path(name_or_path)
        return p, p.stem, str(name_or_path)
    s = str(name_or_path)
    if "/" in s or "\\" in s or s.endswith(".toml"):
        p = Path(s)
        return p, p.stem, s
    p = SCENES_DIR / f"{s}.toml"
    if len(s) > 200 or not p.is_file():
        names = ", ".join(n for n, _ in builtin_scenes())
        raise SceneError(f"{s}: no built-in scene named {s!r} (built-in scenes: {names}; "
                         f"a scene file is a path ending in .toml)")
    return p, s, p.name


def load_scene(name_or_path: str | PathLike) -> Scene:
    """Load a built-in scene by name (``"teapot"``) or a scene file by path."""
    path, name, fname = _resolve(name_or_path)
    raw = read_regular(path, "scene file", TOML_MAX_BYTES, SceneError)
    doc, text = parse_toml(raw, shown(fname), SceneError)
    ctx = _Ctx(fname, _Lines(text))
    return _build_scene(doc, ctx, name, path)


def _build_scene(doc: dict, ctx: _Ctx, name: str, path: Path) -> Scene:
    ctx.keys(doc, "", _TOP_KEYS, required=("image", "camera", "lights", "objects"))
    description = ctx.string(doc.get("description", ""), "description")

    image = ctx.table(doc["image"], "image")
    ctx.keys(image, "image", _IMAGE_KEYS, required=_IMAGE_KEYS)
    width = ctx.integer(image["width"], "image.width")
    height = ctx.integer(image["height"], "image.height")
    from . import design as design_mod

    for key, v in (("width", width), ("height", height)):
        if v <= 0:
            raise ctx.err(f"image.{key}", f"expected a positive integer, got {v}")
        hi = int(design_mod.fields()[key].max)
        if v > hi:
            raise ctx.err(f"image.{key}", f"{key} = {v}; out of range [1, {hi}] (the model's frame limit)")

    camera = _build_camera(doc["camera"], ctx)

    ambient_light: Vec3 = (0.0, 0.0, 0.0)
    if "ambient" in doc:
        amb = ctx.table(doc["ambient"], "ambient")
        ctx.keys(amb, "ambient", _AMBIENT_KEYS)
        if "color" in amb:
            ambient_light = ctx.color(amb["color"], "ambient.color")

    lights_raw = ctx.array_of_tables(doc["lights"], "lights")
    if not lights_raw:
        raise ctx.err("lights", "expected at least one [[lights]] entry")
    if len(lights_raw) > MAX_LIGHTS:
        raise ctx.err("lights", f"expected at most {MAX_LIGHTS} lights (the shader's limit), got {len(lights_raw)}")
    lights = [_build_light(t, ctx, f"lights[{i}]") for i, t in enumerate(lights_raw)]

    materials: dict[str, Material] = {"default": DEFAULT_MATERIAL}
    defined: set[str] = set()
    if "materials" in doc:
        for i, t in enumerate(ctx.array_of_tables(doc["materials"], "materials")):
            key = f"materials[{i}]"
            mname, mat = _build_material(t, ctx, key)
            if mname in defined:
                raise ctx.err(f"{key}.name", f"material {mname!r} is defined twice")
            defined.add(mname)
            materials[mname] = mat

    objects_raw = ctx.array_of_tables(doc["objects"], "objects")
    if not objects_raw:
        raise ctx.err("objects", "expected at least one [[objects]] entry")
    base = path.parent
    objects = [_build_object(t, ctx, f"objects[{i}]", materials, base) for i, t in enumerate(objects_raw)]

    return Scene(
        name=name,
        path=path.resolve(),
        width=width,
        height=height,
        camera=camera,
        ambient_light=ambient_light,
        lights=lights,
        objects=objects,
        description=description,
    )


def _build_camera(value: Any, ctx: _Ctx) -> Camera:
    cam = ctx.table(value, "camera")
    ctx.keys(cam, "camera", _CAMERA_KEYS, required=("position", "target"))
    position = ctx.vec3(cam["position"], "camera.position")
    target = ctx.vec3(cam["target"], "camera.target")
    up = ctx.vec3(cam["up"], "camera.up") if "up" in cam else (0.0, 1.0, 0.0)
    fov = ctx.positive(cam["fov_deg"], "camera.fov_deg") if "fov_deg" in cam else 45.0
    if fov >= 180.0:
        raise ctx.err("camera.fov_deg", f"expected a number between 0 and 180, got {cam['fov_deg']}")
    near = ctx.positive(cam["near"], "camera.near") if "near" in cam else 0.1
    far = ctx.number(cam["far"], "camera.far") if "far" in cam else 100.0
    if far <= near:
        raise ctx.err("camera.far", f"expected a number greater than camera.near ({near}), got {far}")
    view = tuple(t - p for t, p in zip(target, position))
    if max(abs(c) for c in view) == 0.0:
        raise ctx.err("camera.target", "expected a point different from camera.position")
    if max(abs(c) for c in up) == 0.0:
        raise ctx.err("camera.up", "expected a non-zero vector")
    view, up_u = _unit3(view), _unit3(up)  # the parallel test below on unit vectors: no overflow
    cross = (
        view[1] * up_u[2] - view[2] * up_u[1],
        view[2] * up_u[0] - view[0] * up_u[2],
        view[0] * up_u[1] - view[1] * up_u[0],
    )
    if _norm(cross) <= 1e-9:
        raise ctx.err("camera.up", "expected a vector not parallel to the viewing direction")
    viewer = ctx.enum(cam["viewer"], "camera.viewer", VIEWERS) if "viewer" in cam else "infinite"
    projection = ctx.enum(cam["projection"], "camera.projection", PROJECTIONS) if "projection" in cam \
        else "perspective"
    ortho_height = None
    if projection == "orthographic":
        if "fov_deg" in cam:
            raise ctx.err("camera.fov_deg", "an orthographic camera has ortho_height (the view's height in "
                                            "world units), not fov_deg")
        if "ortho_height" not in cam:
            raise ctx.err("camera.ortho_height", "an orthographic camera needs ortho_height (a positive number: "
                                                 "the view's height in world units)")
        ortho_height = ctx.positive(cam["ortho_height"], "camera.ortho_height")
        if viewer == "local":
            raise ctx.err("camera.viewer", "an orthographic camera looks along one direction everywhere: "
                                           "expected 'infinite', got 'local'")
    elif "ortho_height" in cam:
        raise ctx.err("camera.ortho_height", "only for projection = \"orthographic\" (a perspective camera "
                                             "has fov_deg)")
    return Camera(position=position, target=target, up=up, fov_deg=fov, near=near, far=far, viewer=viewer,
                  projection=projection, ortho_height=ortho_height)


def _build_light(t: dict, ctx: _Ctx, key: str) -> Light:
    ctx.keys(t, key, _LIGHT_KEYS)
    kind = ctx.enum(t["type"], f"{key}.type", LIGHT_TYPES) if "type" in t else "directional"
    position = None
    if kind == "point":
        if "position" not in t:
            raise ctx.err(f"{key}.position", "a point light needs a position (3 numbers, world space)")
        if "direction" in t:
            raise ctx.err(f"{key}.direction", "a point light has a position, not a direction")
        position = ctx.vec3(t["position"], f"{key}.position")
    elif "position" in t:
        raise ctx.err(f"{key}.position", "a directional light has a direction, not a position (set type = \"point\")")
    direction = ctx.vec3(t["direction"], f"{key}.direction") if "direction" in t else (0.0, 0.0, -1.0)
    if max(abs(c) for c in direction) == 0.0:  # a tiny vector is a direction: its squares may underflow
        raise ctx.err(f"{key}.direction", "expected a non-zero vector")
    if _norm(direction) < 1e-100:
        direction = _unit3(direction)  # the same direction, at a length whose square is a normal number
    color = ctx.color(t["color"], f"{key}.color") if "color" in t else (1.0, 1.0, 1.0)
    intensity = 1.0
    if "intensity" in t:
        intensity = ctx.number(t["intensity"], f"{key}.intensity")
        if intensity < 0:
            raise ctx.err(f"{key}.intensity", f"expected a number >= 0, got {t['intensity']}")
    return Light(direction=direction, color=color, intensity=intensity, type=kind, position=position)


def _build_material(t: dict, ctx: _Ctx, key: str) -> tuple[str, Material]:
    ctx.keys(t, key, _MATERIAL_KEYS, required=("name",))
    mname = ctx.string(t["name"], f"{key}.name")
    d = DEFAULT_MATERIAL
    ambient = ctx.color(t["ambient"], f"{key}.ambient") if "ambient" in t else d.ambient
    diffuse = ctx.color(t["diffuse"], f"{key}.diffuse") if "diffuse" in t else d.diffuse
    specular = ctx.color(t["specular"], f"{key}.specular") if "specular" in t else d.specular
    shininess = d.shininess
    if "shininess" in t:
        shininess = ctx.number(t["shininess"], f"{key}.shininess")
        if shininess < 1:
            raise ctx.err(f"{key}.shininess", f"expected a number >= 1, got {t['shininess']}")
        if shininess > MAX_SHININESS:
            raise ctx.err(f"{key}.shininess", f"expected a number from 1 to {MAX_SHININESS} (the specular power "
                                              f"unit's exponents), got {t['shininess']}")
    return mname, Material(ambient=ambient, diffuse=diffuse, specular=specular, shininess=shininess)


def _shape_args(shape: str, t: dict, ctx: _Ctx, key: str) -> dict:
    """The checked arguments of a procedural shape, every default filled in."""
    spec = SHAPES[shape]
    args_raw = ctx.table(t.get("shape_args", {}), f"{key}.shape_args")
    ctx.keys(args_raw, f"{key}.shape_args", tuple(spec))
    out: dict = {}
    for arg, (typ, default) in spec.items():
        akey = f"{key}.shape_args.{arg}"
        if arg not in args_raw:
            out[arg] = default
            continue
        v = args_raw[arg]
        if typ is bool:
            out[arg] = ctx.boolean(v, akey)
        elif typ is int:
            n = ctx.integer(v, akey)
            lo, hi = SHAPE_INT_RANGES[(shape, arg)]
            if n < lo:
                raise ctx.err(akey, f"expected an integer >= {lo}, got {n}")
            if n > hi:
                raise ctx.err(akey, f"expected an integer from {lo} to {hi}, got {n}")
            out[arg] = n
        elif arg in SHAPE_FLOAT_RANGES:
            lo, hi, open_ = SHAPE_FLOAT_RANGES[arg]
            x = ctx.number(v, akey)
            if (open_ and not lo < x < hi) or (not open_ and not lo <= x <= hi):
                raise ctx.err(akey, f"expected a number {'between' if open_ else 'from'} {lo:g} "
                                    f"{'and' if open_ else 'to'} {hi:g}, got {v}")
            out[arg] = x
        else:
            out[arg] = ctx.positive(v, akey)
    if shape == "torus" and not out["minor"] < out["major"]:
        raise ctx.err(f"{key}.shape_args.minor", f"expected a number smaller than major ({out['major']:g}: the "
                                                 f"tube may not cross the axis), got {out['minor']:g}")
    return out


def _build_object(t: dict, ctx: _Ctx, key: str, materials: dict[str, Material], base: Path) -> Object:
    ctx.keys(t, key, _OBJECT_KEYS)
    has_mesh, has_shape = "mesh" in t, "shape" in t
    if has_mesh == has_shape:
        raise ctx.err(f"{key}.mesh", "expected exactly one of 'mesh' or 'shape'")
    mesh_path: str | None = None
    shape: str | None = None
    shape_args: dict = {}
    if has_mesh:
        if "shape_args" in t:
            raise ctx.err(f"{key}.shape_args", "only allowed together with 'shape'")
        ref = ctx.string(t["mesh"], f"{key}.mesh")
        if ref.startswith("builtin:"):
            stem = ref[len("builtin:"):]
            p = next((q for q in (MESHES_DIR / f"{stem}{suf}" for suf in MESH_SUFFIXES) if q.is_file()),
                     MESHES_DIR / f"{stem}.obj")
            if not stem or "/" in stem or not p.is_file():
                avail = ", ".join(sorted({"builtin:" + q.stem for suf in MESH_SUFFIXES
                                          for q in MESHES_DIR.glob(f"*{suf}")}))
                raise ctx.err(f"{key}.mesh", f"no built-in mesh {ref!r} (available: {avail})")
        else:
            p = Path(ref)
            if not p.is_absolute():
                p = base / p
            try:
                read_ok = p.is_file()
            except OSError as exc:  # a name too long for the file system, a loop of links
                raise ctx.err(f"{key}.mesh", f"cannot use mesh file {shown(ref)}: {exc.strerror or exc}"
                              + (" (a name may have 255 characters)" if exc.errno == 36 else "")) from None
            if not read_ok and p.exists():
                import stat as stat_mod

                mode = p.stat().st_mode
                kind = ("a FIFO" if stat_mod.S_ISFIFO(mode) else "a directory" if stat_mod.S_ISDIR(mode)
                        else "a device" if stat_mod.S_ISCHR(mode) or stat_mod.S_ISBLK(mode) else "a special file")
                raise ctx.err(f"{key}.mesh", f"cannot read mesh file {shown(ref)!r}: {kind}, not a regular file")
            if not read_ok:
                raise ctx.err(f"{key}.mesh", f"mesh file not found: {shown(ref)!r} (looked for {shown(p)})")
        mesh_path = str(p.resolve())
        try:  # read and check the mesh now (cached for object_mesh), so errors name the object
            st = Path(mesh_path).stat()
            _cached_mesh(mesh_path, st.st_mtime_ns, st.st_size)
        except ValueError as exc:  # MeshError: FILE:LINE: what
            raise ctx.err(f"{key}.mesh", str(exc)) from None
        except OSError as exc:
            raise ctx.err(f"{key}.mesh", f"cannot read mesh file {p}: {exc.strerror or exc}") from None
    else:
        shape = ctx.enum(t["shape"], f"{key}.shape", tuple(SHAPES))
        shape_args = _shape_args(shape, t, ctx, key)

    material = DEFAULT_MATERIAL
    if "material" in t:
        mname = ctx.string(t["material"], f"{key}.material")
        if mname not in materials:
            raise ctx.err(
                f"{key}.material",
                f"unknown material {mname!r} (defined: {', '.join(sorted(materials))})",
            )
        material = materials[mname]

    translate = ctx.vec3(t["translate"], f"{key}.translate") if "translate" in t else (0.0, 0.0, 0.0)
    rotate = ctx.vec3(t["rotate_deg"], f"{key}.rotate_deg") if "rotate_deg" in t else (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    if "scale" in t:
        s = t["scale"]
        if isinstance(s, list):
            scale = ctx.vec3(s, f"{key}.scale")
        elif isinstance(s, (int, float)) and not isinstance(s, bool):
            v = ctx.number(s, f"{key}.scale")
            scale = (v, v, v)
        else:
            raise ctx.err(f"{key}.scale", f"expected a number or 3 numbers, got {_tname(s)}")
        if 0.0 in scale:
            raise ctx.err(f"{key}.scale", f"expected non-zero scale factors, got {list(scale)}")
        if min(abs(c) for c in scale) < MIN_SCALE:
            raise ctx.err(f"{key}.scale", f"expected non-zero scale factors of magnitude at least {MIN_SCALE:g}, "
                                          f"got {list(scale)}")
    shading = ctx.enum(t["shading"], f"{key}.shading", SHADINGS) if "shading" in t else "gouraud"
    normals = ctx.enum(t["normals"], f"{key}.normals", NORMAL_SOURCES) if "normals" in t else "area"
    keep = ctx.boolean(t["keep_polygons"], f"{key}.keep_polygons") if "keep_polygons" in t else False
    crease = None
    if "crease_deg" in t:
        crease = ctx.number(t["crease_deg"], f"{key}.crease_deg")
        if not 0.0 <= crease <= MAX_CREASE:
            raise ctx.err(f"{key}.crease_deg", f"expected a number of degrees from 0 to {MAX_CREASE:g}, "
                                               f"got {t['crease_deg']}")
        if normals == "file":
            raise ctx.err(f"{key}.crease_deg", "applies to computed normals (normals = area, angle or average), "
                                               "not to the file's normals")
    return Object(
        mesh=mesh_path,
        shape=shape,
        shape_args=shape_args,
        translate=translate,
        rotate_deg=rotate,
        scale=scale,
        shading=shading,
        normals=normals,
        keep_polygons=keep,
        material=material,
        crease_deg=crease,
    )


def builtin_scenes() -> list[tuple[str, str]]:
    """[(name, description)] of the scene files shipped in pyharness/scenes, sorted by name."""
    out = []
    for p in sorted(SCENES_DIR.glob("*.toml")):
        try:
            desc = tomllib.loads(p.read_text(encoding="utf-8")).get("description", "")
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            desc = ""
        out.append((p.stem, desc if isinstance(desc, str) else ""))
    out.sort(key=lambda nd: nd[0])
    return out


# ----------------------------------------------------------------------------
# meshes of objects
# ----------------------------------------------------------------------------


@lru_cache(maxsize=16)
def _cached_mesh(path: str, mtime_ns: int, size: int) -> Mesh:
    m = load_mesh(path)
    _freeze(m)
    return m


_GENERATORS = {"sphere": uv_sphere, "quad": quad, "icosphere": icosphere, "torus": torus, "cylinder": cylinder,
               "cube": cube, "quad_grid": quad_grid}


@lru_cache(maxsize=32)
def _cached_shape(shape: str, args: tuple) -> Mesh:
    m = _GENERATORS[shape](**dict(args))
    _freeze(m)
    return m


def _freeze(m: Mesh) -> None:
    for a in (m.positions, m.face_offsets, m.face_indices, m.normals):
        if a is not None:
            a.flags.writeable = False


def object_mesh(obj: Object) -> Mesh:
    """The (cached, read-only) mesh of a scene object: its mesh file or its procedural shape."""
    if obj.mesh is not None:
        st = Path(obj.mesh).stat()
        return _cached_mesh(obj.mesh, st.st_mtime_ns, st.st_size)
    if obj.shape is None:
        raise ValueError("object has neither a mesh nor a shape")
    return _cached_shape(obj.shape, tuple(sorted(obj.shape_args.items())))
