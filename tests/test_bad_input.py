"""A catalogue of bad inputs, each run through the real command line, each with a clear error.

Every entry of CATALOGUE is one bad input: a scene file (``spanfx render FILE.toml``) that
differs from a known-good base scene by one edit (TOML syntax, unknown keys in every table,
wrong types, out-of-range values, NaN and infinities, bad enums, degenerate geometry, missing
or unknown references); an OBJ mesh that such a scene references (bad or zero face indices,
NaN coordinates, short faces, no faces, non-numbers); a design file (``--design``: unknown
fields, wrong types, out-of-range values and combinations, TOML syntax, missing or unreadable
files); a command-line option (unknown scene, ``--width``/``--height``/``--seed`` out of range,
``--out`` that is a file); or a golden vector directory replayed by ``build/spanfx-sim`` after
one kind of damage to a copy of a committed set (truncated, non-hex or missing hex files,
sha256 mismatch, nonzero padding, a manifest that is not JSON, lacks ``files`` or
``format_version``, or carries an unknown or out-of-range design field or a wrong layout). Each
run must exit with status 2, print on stderr one message that starts ``spanfx: error:`` (or
``spanfx-sim:``), names the file and the key, line or record, and says what was expected (the
entry lists the exact words), show no Python traceback, and leave the working directory exactly
as it was: no ``--out`` directory created, an existing one unchanged byte for byte.
``test_base_inputs_are_good`` checks that the unedited base inputs succeed, so that each
failure comes from the one bad edit.
"""

from __future__ import annotations

import hashlib
import json
import os
import struct
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import pytest

ROOT = Path(__file__).resolve().parent.parent
SIM = ROOT / "build" / "spanfx-sim"
VECTOR_SET = ROOT / "vectors" / "quad_polygon"

TRI_OBJ = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n"

# a binary PLY whose face list count is -5: read as "the rest of the file" by a careless reader
NEG_PLY = (b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
           b"property float z\nelement face 1\nproperty list int int vertex_indices\nend_header\n"
           + struct.pack("<12f", -1, -1, 0, 1, -1, 0, 0, 1, 0, 1, 1, 0) + struct.pack("<4i", -5, 0, 1, 2))

# line numbers matter: the TOML syntax error below is on line 3
BASE_SCENE = """\
description = "bad-input catalogue base: one triangle"
[image]
width = 32
height = 32
[camera]
position = [0, 0, 3]
target = [0, 0, 0]
fov_deg = 45
near = 0.1
far = 10
viewer = "infinite"
[ambient]
color = [0.1, 0.1, 0.1]
[[lights]]
direction = [0, 0, -1]
color = [1, 1, 1]
intensity = 1.0
[[materials]]
name = "white"
diffuse = [0.8, 0.8, 0.8]
shininess = 8
[[objects]]
mesh = "tri.obj"
material = "white"
translate = [0, 0, 0]
scale = 1.0
shading = "gouraud"
normals = "area"
"""

SMALL = ("--width", "16", "--height", "16")


@dataclass
class Case:
    id: str
    argv: list[str]                       # after `python -m pyharness`, or after spanfx-sim
    words: tuple[str, ...]                # each must appear in stderr
    files: dict[str, str | bytes] = field(default_factory=dict)
    sim: bool = False
    setup: Callable[[Path], None] | None = None  # extra preparation in the working directory
    out_exists: bool = False              # out/ exists beforehand (with a file) and must stay unchanged


def edit(old: str, new: str, *more: str) -> str:
    """The base scene with old replaced by new (and each further old, new pair of more)."""
    text = BASE_SCENE
    pairs = [(old, new), *zip(more[::2], more[1::2])]
    for o, n in pairs:
        assert text.count(o) == 1, f"catalogue: {o!r} is not one unique piece of the base scene"
        text = text.replace(o, n)
    return text


def scene(id: str, old: str | tuple[str, ...], new: str, *words: str, extra: dict | None = None,
          out_exists: bool = False) -> Case:
    """A scene file that differs from BASE_SCENE by one edit (old -> new; old may be a tuple
    (old, new, old2, new2, ...) to add further replacements, then new is the first one's)."""
    edits = (old, new) if isinstance(old, str) else (old[0], new, *old[1:])
    files = {"scene.toml": edit(*edits), "tri.obj": TRI_OBJ, **(extra or {})}
    return Case(id, ["render", "scene.toml", "--out", "out"], ("scene.toml", *words), files, out_exists=out_exists)


def mesh(id: str, obj: str, *words: str) -> Case:
    files = {"scene.toml": edit('mesh = "tri.obj"', 'mesh = "bad.obj"'), "bad.obj": obj}
    return Case(id, ["render", "scene.toml", "--out", "out"], ("scene.toml", "objects[0].mesh", *words), files)


def design(id: str, text: str | bytes, *words: str) -> Case:
    return Case(id, ["render", "quad", "--design", "d.toml", "--out", "out", *SMALL], ("d.toml", *words),
                {"d.toml": text})


def cli(id: str, argv: list[str], *words: str, out_exists: bool = False) -> Case:
    return Case(id, argv, words, out_exists=out_exists)


# -- vector directories: a copy of a committed set, then one kind of damage


def _manifest(d: Path) -> dict:
    return json.loads((d / "manifest.json").read_text())


def _put(d: Path, name: str, data: bytes, fix_sha: bool = True, fix_records: bool = False) -> None:
    (d / name).write_bytes(data)
    m = _manifest(d)
    if fix_sha:
        m["files"][name]["sha256"] = hashlib.sha256(data).hexdigest()
    if fix_records:
        m["files"][name]["records"] = data.count(b"\n")
    (d / "manifest.json").write_text(json.dumps(m, indent=1))


def _edit_manifest(fn: Callable[[dict], None]) -> Callable[[Path], None]:
    def go(d: Path) -> None:
        m = _manifest(d)
        fn(m)
        (d / "manifest.json").write_text(json.dumps(m, indent=1))
    return go


def _hex(name: str, fn: Callable[[bytes], bytes], fix_sha: bool = True, fix_records: bool = False):
    def go(d: Path) -> None:
        _put(d, name, fn((d / name).read_bytes()), fix_sha, fix_records)
    return go


def _set_top_pad_bit(data: bytes) -> bytes:
    # span_dda.hex: 95-bit records in 24 digits, so the top bit of each line is padding
    return bytes([ord("8") if data[0] == ord("0") else data[0] | 0x08]) + data[1:]


def _replace_text(name: str, old: str, new: str):
    def go(d: Path) -> None:
        text = (d / name).read_text()
        assert old in text
        (d / name).write_text(text.replace(old, new, 1))
    return go


def vec(id: str, damage: Callable[[Path], None], *words: str) -> Case:
    return Case(id, ["vec"], words, sim=True, setup=damage)


def _del(*keys):
    def fn(m):
        obj = m
        for k in keys[:-1]:
            obj = obj[k]
        del obj[keys[-1]]
    return fn


def _set(value, *keys):
    def fn(m):
        obj = m
        for k in keys[:-1]:
            obj = obj[k]
        obj[keys[-1]] = value
    return fn


CATALOGUE: list[Case] = [
    # ---------------------------------------------------------------- scene files: syntax, keys
    scene("scene_toml_syntax", "width = 32", "width = = 32", "TOML syntax error", "line 3"),
    scene("scene_not_utf8", 'description = "bad-input catalogue base: one triangle"',
          'description = "caf\udce9"', "not UTF-8 text", "line 1"),
    scene("scene_unknown_top_key", "[image]", "colour = 3\n[image]", ": colour: unknown key", "allowed keys"),
    scene("scene_unknown_image_key", "height = 32", "height = 32\ndepth = 8", "image.depth: unknown key"),
    scene("scene_unknown_camera_key", "viewer = \"infinite\"", "viewer = \"infinite\"\nlens = 35",
          "camera.lens: unknown key", "allowed keys: position, target"),
    scene("scene_unknown_light_key", "intensity = 1.0", "intensity = 1.0\ncolour = [1, 1, 1]",
          "lights[0].colour: unknown key", "allowed keys: direction, color"),
    scene("scene_unknown_material_key", "shininess = 8", "shininess = 8\nshine = 3",
          "materials[0].shine: unknown key", "allowed keys: name"),
    scene("scene_unknown_object_key", 'normals = "area"', 'normals = "area"\nsmooth = true',
          "objects[0].smooth: unknown key", "allowed keys: mesh, shape"),
    scene("scene_unknown_shape_arg", 'mesh = "tri.obj"', 'shape = "sphere"\nshape_args = { radial = 3 }',
          "objects[0].shape_args.radial: unknown key", "allowed keys: segments, rings, radius"),
    # ---------------------------------------------------------------- scene files: types
    scene("scene_width_string", "width = 32", 'width = "32"', "image.width: expected an integer, got string '32'"),
    scene("scene_width_float", "width = 32", "width = 32.5", "image.width: expected an integer, got float 32.5"),
    scene("scene_vec3_two_numbers", "position = [0, 0, 3]", "position = [0, 3]",
          "camera.position: expected 3 numbers, got 2"),
    scene("scene_vec3_string_item", "target = [0, 0, 0]", 'target = [0, "0", 0]',
          "camera.target[1]: expected a number, got string '0'"),
    scene("scene_fov_bool", "fov_deg = 45", "fov_deg = true", "camera.fov_deg: expected a number, got boolean true"),
    scene("scene_no_lights", "[[lights]]\ndirection = [0, 0, -1]\ncolor = [1, 1, 1]\nintensity = 1.0\n",
          "", ": lights: missing required key (expected at least one [[lights]] entry)"),
    scene("scene_keep_polygons_int", 'normals = "area"', 'normals = "area"\nkeep_polygons = 1',
          "objects[0].keep_polygons: expected true or false, got integer 1"),
    # ---------------------------------------------------------------- scene files: ranges
    scene("scene_width_zero", "width = 32", "width = 0", "image.width: expected a positive integer, got 0"),
    scene("scene_height_negative", "height = 32", "height = -4", "image.height: expected a positive integer, got -4"),
    scene("scene_fov_180", "fov_deg = 45", "fov_deg = 180", "camera.fov_deg: expected a number between 0 and 180"),
    scene("scene_near_negative", "near = 0.1", "near = -1", "camera.near: expected a positive number, got -1"),
    scene("scene_near_ge_far", "near = 0.1", "near = 10", "camera.far: expected a number greater than camera.near"),
    scene("scene_shininess_zero", "shininess = 8", "shininess = 0", "materials[0].shininess: expected a number >= 1"),
    scene("scene_shininess_too_big", "shininess = 8", "shininess = 5000",
          "materials[0].shininess: expected a number from 1 to 2048", "5000"),
    scene("scene_negative_intensity", "intensity = 1.0", "intensity = -0.5",
          "lights[0].intensity: expected a number >= 0, got -0.5"),
    scene("scene_negative_colour", "diffuse = [0.8, 0.8, 0.8]", "diffuse = [0.8, -0.1, 0.8]",
          "materials[0].diffuse: expected non-negative colour components"),
    scene("scene_sphere_segments_2", 'mesh = "tri.obj"', 'shape = "sphere"\nshape_args = { segments = 2 }',
          "objects[0].shape_args.segments: expected an integer >= 3, got 2"),
    scene("scene_sphere_segments_huge", 'mesh = "tri.obj"', 'shape = "sphere"\nshape_args = { rings = 1000000000 }',
          "objects[0].shape_args.rings: expected an integer from 2 to"),
    scene("scene_too_many_lights", "[[materials]]", "[[lights]]\n" * 4 + "[[materials]]",
          "lights: expected at most 4 lights", "got 5"),
    # ---------------------------------------------------------------- scene files: NaN and infinities
    scene("scene_nan_fov", "fov_deg = 45", "fov_deg = nan", "camera.fov_deg: expected a finite number, got nan"),
    scene("scene_inf_translate", "translate = [0, 0, 0]", "translate = [0, inf, 0]",
          "objects[0].translate[1]: expected a finite number, got inf"),
    scene("scene_nan_colour", "color = [1, 1, 1]", "color = [1, nan, 1]",
          "lights[0].color[1]: expected a finite number, got nan"),
    scene("scene_minus_inf_far", "far = 10", "far = -inf", "camera.far: expected a finite number, got -inf"),
    scene("scene_huge_translate", "translate = [0, 0, 0]", "translate = [1e300, 0, 0]",
          "objects[0].translate[0]: expected a number of magnitude at most 1e+12, got 1e+300"),
    scene("scene_huge_intensity", "intensity = 1.0", "intensity = 1e40",
          "lights[0].intensity: expected a number of magnitude at most 1e+12"),
    scene("scene_nan_scale", "scale = 1.0", "scale = nan", "objects[0].scale: expected a finite number, got nan"),
    # ---------------------------------------------------------------- scene files: enums
    scene("scene_bad_shading", 'shading = "gouraud"', 'shading = "smooth"',
          "objects[0].shading: expected one of 'flat', 'gouraud', 'phong', got 'smooth'"),
    scene("scene_bad_normals", 'normals = "area"', 'normals = "vertex"',
          "objects[0].normals: expected one of 'area', 'angle', 'average', 'file', got 'vertex'"),
    scene("scene_bad_light_type", "direction = [0, 0, -1]", 'type = "spot"',
          "lights[0].type: expected one of 'directional', 'point', got 'spot'"),
    scene("scene_bad_viewer", 'viewer = "infinite"', 'viewer = "orthographic"',
          "camera.viewer: expected one of 'infinite', 'local', got 'orthographic'"),
    scene("scene_bad_shape", 'mesh = "tri.obj"', 'shape = "dodecahedron"',
          "objects[0].shape: expected one of 'sphere', 'quad', 'icosphere', 'torus', 'cylinder', 'cube', 'quad_grid', got 'dodecahedron'"),
    # ---------------------------------------------------------------- scene files: references, structure
    scene("scene_point_light_no_position", "direction = [0, 0, -1]", 'type = "point"',
          "lights[0].position: a point light needs a position"),
    scene("scene_directional_with_position", "direction = [0, 0, -1]", "position = [1, 2, 3]",
          "lights[0].position: a directional light has a direction, not a position"),
    scene("scene_missing_mesh", 'mesh = "tri.obj"', 'mesh = "nope.obj"',
          "objects[0].mesh: mesh file not found: 'nope.obj'"),
    scene("scene_unknown_builtin_mesh", 'mesh = "tri.obj"', 'mesh = "builtin:kettle"',
          "objects[0].mesh: no built-in mesh 'builtin:kettle'", "builtin:teapot"),
    scene("scene_unknown_material", 'material = "white"', 'material = "gold"',
          "objects[0].material: unknown material 'gold'", "defined: default, white"),
    scene("scene_duplicate_material", "[[objects]]", '[[materials]]\nname = "white"\n[[objects]]',
          "materials[1].name: material 'white' is defined twice"),
    scene("scene_mesh_and_shape", 'mesh = "tri.obj"', 'mesh = "tri.obj"\nshape = "sphere"',
          "objects[0].mesh: expected exactly one of 'mesh' or 'shape'"),
    scene("scene_no_objects", BASE_SCENE[BASE_SCENE.index("[[objects]]"):], "",
          ": objects: missing required key (expected at least one [[objects]] entry)"),
    scene("scene_empty_objects", (BASE_SCENE[BASE_SCENE.index("[[objects]]"):], "[image]", "objects = []\n[image]"), "",
          "objects: expected at least one [[objects]] entry"),
    scene("scene_file_normals_without_mesh_normals", 'normals = "area"', 'normals = "file"',
          "objects[0].normals: 'file' needs a mesh with one normal per position"),
    # ---------------------------------------------------------------- scene files: degenerate geometry
    scene("scene_camera_target_is_position", "target = [0, 0, 0]", "target = [0, 0, 3]",
          "camera.target: expected a point different from camera.position"),
    scene("scene_camera_up_parallel", "viewer = \"infinite\"", "viewer = \"infinite\"\nup = [0, 0, 5]",
          "camera.up: expected a vector not parallel to the viewing direction"),
    scene("scene_zero_light_direction", "direction = [0, 0, -1]", "direction = [0, 0, 0]",
          "lights[0].direction: expected a non-zero vector"),
    scene("scene_zero_scale", "scale = 1.0", "scale = [1, 0, 1]", "objects[0].scale: expected non-zero scale factors"),
    scene("scene_tiny_scale", "scale = 1.0", "scale = 1e-300",
          "objects[0].scale: expected non-zero scale factors of magnitude at least 1e-12"),
    scene("scene_bad_with_existing_out", "width = 32", "width = 0", "image.width", out_exists=True),
    # ---------------------------------------------------------------- mesh files
    mesh("mesh_face_index_out_of_range", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n",
         "bad.obj:4: face index 7 out of range (mesh has 3 vertices)"),
    mesh("mesh_face_index_0", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
         "bad.obj:4: face index 0 is invalid (OBJ indices start at 1)"),
    mesh("mesh_negative_index_out_of_range", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n",
         "bad.obj:4: face index -4 out of range (only 3 vertices defined so far)"),
    mesh("mesh_nan_coordinate", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n",
         "bad.obj:2: non-finite coordinate in 'v' statement"),
    mesh("mesh_face_two_vertices", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n",
         "bad.obj:4: face has 2 vertices, needs at least 3"),
    mesh("mesh_empty", "# nothing here\nv 0 0 0\n", "bad.obj:2: empty mesh (no faces)"),
    mesh("mesh_empty_file", "", "bad.obj:0: empty mesh (no faces)"),
    mesh("mesh_non_number", "v 0 0 0\nv 1 x 0\nv 0 1 0\nf 1 2 3\n", "bad.obj:2: bad number 'x' in 'v' statement"),
    mesh("mesh_vertex_two_numbers", "v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", "bad.obj:2: 'v' needs 3 numbers, got 2"),
    mesh("mesh_bad_face_token", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3/x\n",
         "bad.obj:4: bad number in face vertex '3/x'"),
    mesh("mesh_normal_index_out_of_range", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//2\n",
         "bad.obj:5: normal index 2 out of range (only 1 normals defined so far)"),
    # ---------------------------------------------------------------- design files
    design("design_unknown_field", "bogus_bits = 3\n", "unknown design field 'bogus_bits'", "known fields: width"),
    design("design_int_given_float", "dda_frac_bits = 2.5\n", "dda_frac_bits = 2.5; expected an integer in [4, 32]"),
    design("design_bool_given_int", "prestep = 1\n", "prestep = 1; expected true or false"),
    design("design_int_given_bool", "out_bits = true\n", "out_bits = true; expected an integer in [8, 16]"),
    design("design_enum_not_in_list", 'out_round = "nearest"\n',
           'out_round = "nearest"; expected one of trunc, half_up'),
    design("design_enum_given_int", "norm_method = 2\n", "norm_method = 2; expected one of exact, none"),
    design("design_int_not_in_list", "pixels_per_clock = 3\n", "pixels_per_clock = 3; expected one of 1, 2, 4, 8, 16"),
    design("design_width_too_big", "width = 9000\n", "width = 9000; out of range [1, 8192]"),
    design("design_subpixel_bits_9", "subpixel_bits = 9\n", "subpixel_bits = 9; out of range [0, 8]"),
    design("design_real_nan", "clock_mhz = nan\n", "clock_mhz = nan; expected a finite number in [1, 10000]"),
    design("design_dda_below_color", "dda_frac_bits = 8\n",
           "design field dda_frac_bits = 8 must be >= color_frac_bits = 12"),
    design("design_power_lut_ge_frac", "power_lut_bits = 12\npower_frac_bits = 12\n",
           "design field power_lut_bits = 12 must be < power_frac_bits = 12"),
    design("design_width_beyond_coord_bits", "coord_int_bits = 8\nwidth = 300\n",
           "width = 300", "coord_int_bits"),
    design("design_toml_syntax", 'out_bits = 8\nout_round = trunc\n', "TOML syntax error", "line 2"),
    design("design_table", "[dda]\nfrac_bits = 8\n", "unknown design field 'dda'"),
    design("design_not_utf8", b"out_round = \"\xff\"\n", "not UTF-8 text", "line 1"),
    Case("design_missing_file", ["render", "quad", "--design", "nope.toml", "--out", "out"],
         ("nope.toml", "design file not found")),
    Case("design_is_a_directory", ["render", "quad", "--design", "adir", "--out", "out"],
         ("adir", "cannot read design file"), setup=lambda t: (t / "adir").mkdir()),
    Case("design_bad_vectors_existing_out", ["vectors", "quad", "--design", "d.toml", "--out", "out", *SMALL],
         ("d.toml", "subpixel_bits = 9; out of range [0, 8]"), {"d.toml": "subpixel_bits = 9\n"}, out_exists=True),
    # ---------------------------------------------------------------- command line
    cli("cli_unknown_scene", ["render", "no_such_scene", "--out", "out"],
        "no built-in scene named 'no_such_scene'", "built-in scenes: ", "teapot"),
    cli("cli_width_0", ["render", "quad", "--width", "0", "--out", "out"],
        "--width 0: expected an integer from 1 to 8192"),
    cli("cli_width_negative", ["render", "quad", "--width", "-5", "--out", "out"],
        "--width -5: expected an integer from 1 to 8192"),
    cli("cli_width_20000", ["render", "quad", "--width", "20000", "--out", "out"],
        "--width 20000: expected an integer from 1 to 8192"),
    cli("cli_height_0", ["render", "quad", "--height", "0", "--out", "out"],
        "--height 0: expected an integer from 1 to 8192"),
    cli("cli_width_not_int", ["render", "quad", "--width", "wide", "--out", "out"],
        "argument --width: invalid int value: 'wide'"),
    cli("cli_vectors_width_0_existing_out", ["vectors", "quad", "--width", "0", "--out", "out"],
        "--width 0: expected an integer from 1 to 8192", out_exists=True),
    cli("cli_vectors_negative_seed", ["vectors", "quad", "--seed", "-1", "--out", "out", *SMALL],
        "--seed -1: expected an integer from 0 to 18446744073709551615"),
    cli("cli_vectors_unknown_scene_existing_out", ["vectors", "no_such_scene", "--out", "out"],
        "no built-in scene named 'no_such_scene'", out_exists=True),
    Case("cli_out_is_a_file", ["render", "quad", "--out", "out.png", *SMALL],
         ("--out out.png: exists and is not a directory",), {"out.png": b"\x89PNG keep me"}),
    Case("cli_vectors_out_is_a_file", ["vectors", "quad", "--out", "out.png", *SMALL],
         ("--out out.png: exists and is not a directory",), {"out.png": b"\x89PNG keep me"}),
    # ---------------------------------------------------------------- vector directories (spanfx-sim)
    vec("vec_truncated_hex", _hex("span_dda.hex", lambda b: b[: len(b) // 2 + 7]),
        "vec/span_dda.hex: 16207 bytes, expected 1296 records of 25 bytes", "truncated file"),
    vec("vec_truncated_hex_sha", _hex("span_dda.hex", lambda b: b[: len(b) // 2], fix_sha=False),
        "vec/span_dda.hex: sha256", "does not match the manifest", "truncated"),
    vec("vec_non_hex_character", _hex("span_dda.hex", lambda b: b[:30] + b"g" + b[31:]),
        "vec/span_dda.hex: line 2 column 6: 'g' is not a hex digit", "expected 24 hex digits"),
    vec("vec_short_line", _hex("pixels.hex", lambda b: b[:5] + b[6:25] + b"0" + b[25:]),
        "vec/pixels.hex: line 1: expected 20 hex digits and a newline, got 19 characters"),
    vec("vec_long_line", _hex("pixels.hex", lambda b: b[:5] + b"0" + b[5:25] + b[26:]),
        "vec/pixels.hex: line 1: expected 20 hex digits and a newline, got more than 20 characters"),
    vec("vec_padding_bit_set", _hex("span_dda.hex", _set_top_pad_bit),
        "vec/span_dda.hex: line 1", "padding", "must be zero"),
    vec("vec_missing_file", lambda d: (d / "span_dda.hex").unlink(),
        "cannot read vec/span_dda.hex", "No such file"),
    vec("vec_sha_mismatch", _hex("pixels.hex", lambda b: b[:-2] + (b"1" if b[-2:-1] == b"0" else b"0") + b"\n",
                                 fix_sha=False),
        "vec/pixels.hex: sha256", "does not match the manifest's"),
    vec("vec_manifest_not_json", _replace_text("manifest.json", '"seed":', '"seed" '),
        "vec/manifest.json", "not valid JSON", "line ", "expected ':'"),
    vec("vec_manifest_truncated", lambda d: (d / "manifest.json").write_bytes((d / "manifest.json").read_bytes()[:-40]),
        "vec/manifest.json", "not valid JSON"),
    vec("vec_manifest_missing", lambda d: (d / "manifest.json").unlink(), "cannot read vec/manifest.json"),
    vec("vec_manifest_unknown_design_field", _edit_manifest(_set(3, "design", "bogus_bits")),
        "vec/manifest.json", "design field 'bogus_bits' is unknown"),
    vec("vec_manifest_design_out_of_range", _edit_manifest(_set(9, "design", "subpixel_bits")),
        "vec/manifest.json: design field subpixel_bits = 9 is out of range [0, 8]"),
    vec("vec_manifest_design_combination", _edit_manifest(_set(8, "design", "dda_frac_bits")),
        "vec/manifest.json: design field dda_frac_bits = 8 must be >= color_frac_bits"),
    vec("vec_manifest_design_wrong_type", _edit_manifest(_set("wide", "design", "width")),
        "vec/manifest.json", "design.width", "expected a number"),
    vec("vec_manifest_auto_as_zero", _edit_manifest(_set(0, "design", "coord_int_bits")),
        "vec/manifest.json: design.coord_int_bits = 0", "expected \"auto\" or a number in [8, 15]"),
    vec("vec_manifest_auto_misspelt", _edit_manifest(_set("automatic", "design", "depth_bits")),
        "vec/manifest.json", "design.depth_bits", "expected a number or \"auto\""),
    vec("vec_manifest_no_chip", _edit_manifest(_del("chip")),
        "vec/manifest.json", "\"chip\" is missing or malformed"),
    vec("vec_manifest_chip_not_needed", _edit_manifest(_set(True, "chip", "depth")),
        "vec/manifest.json", "\"chip\" has 1 colour channel and a depth unit, but the stream of these vectors needs 1 and none"),
    vec("vec_manifest_no_files", _edit_manifest(_del("files")),
        "vec/manifest.json", "\"files\"", "expected an object"),
    vec("vec_manifest_no_design", _edit_manifest(_del("design")),
        "vec/manifest.json", "\"design\"", "expected an object"),
    vec("vec_manifest_format_version", _edit_manifest(_set(1, "format_version")),
        "vec/manifest.json", "format_version", "expected 2"),
    vec("vec_manifest_file_entry_missing", _edit_manifest(_del("files", "pixels.hex")),
        "vec/manifest.json", "pixels.hex", "no entry"),
    vec("vec_manifest_negative_records", _edit_manifest(_set(-1, "files", "pixels.hex", "records")),
        "vec/manifest.json", "pixels.hex", "records", "non-negative integer"),
    vec("vec_manifest_layout", _edit_manifest(lambda m: m["files"]["span_dda.hex"]["fields"][0].update(bits=25)),
        "vec/manifest.json", "span_dda.hex", "field 0", "prim"),
    Case("vec_not_a_directory", ["nowhere"], ("cannot read nowhere/manifest.json", "No such file"), sim=True),
    # ================================================================ inputs under abuse, by class
    # ---- class A: inputs that would hang or exhaust memory (regular files only, reads bounded)
    Case("scene_is_a_fifo", ["render", "scene.toml", "--out", "out"], ("scene.toml", "a FIFO, not a regular file"),
         setup=lambda t: os.mkfifo(t / "scene.toml")),
    Case("scene_is_dev_zero", ["render", "/dev/zero", "--out", "out"], ("/dev/zero", "a device, not a regular file")),
    Case("design_is_a_fifo", ["render", "quad", "--design", "d.toml", "--out", "out", *SMALL],
         ("d.toml", "cannot read design file: a FIFO"), setup=lambda t: os.mkfifo(t / "d.toml")),
    Case("design_is_dev_zero", ["render", "quad", "--design", "/dev/zero", "--out", "out", *SMALL],
         ("/dev/zero", "cannot read design file: a device")),
    Case("space_is_a_fifo", ["sweep", "s.toml", "--out", "out"], ("s.toml", "design space file: a FIFO"),
         setup=lambda t: os.mkfifo(t / "s.toml")),
    Case("mesh_is_a_fifo", ["render", "scene.toml", "--out", "out"],
         ("scene.toml", "objects[0].mesh", "fifo.obj", "a FIFO, not a regular file"),
         {"scene.toml": edit('mesh = "tri.obj"', 'mesh = "fifo.obj"')}, setup=lambda t: os.mkfifo(t / "fifo.obj")),
    Case("scene_too_large", ["render", "scene.toml", "--out", "out"],
         ("scene.toml", "more than a scene file may have (16,777,216)"),
         {"scene.toml": BASE_SCENE.replace('description = "', "#" + "x" * (16 << 20) + '\ndescription = "')}),
    vec("vec_hex_is_a_fifo", lambda d: ((d / "span_dda.hex").unlink(), os.mkfifo(d / "span_dda.hex")),
        "vec/span_dda.hex: not a regular file (a FIFO)"),
    vec("vec_hex_is_dev_zero", lambda d: ((d / "span_dda.hex").unlink(), (d / "span_dda.hex").symlink_to("/dev/zero")),
        "vec/span_dda.hex: not a regular file (a device)"),
    vec("vec_manifest_is_a_fifo", lambda d: ((d / "manifest.json").unlink(), os.mkfifo(d / "manifest.json")),
        "vec/manifest.json: not a regular file (a FIFO)"),
    vec("vec_hex_longer_than_its_records", _hex("span_dda.hex", lambda b: b * 3),
        "vec/span_dda.hex", "more than the", "the manifest's records allow"),
    vec("vec_records_beyond_any_file", _edit_manifest(lambda m: m["files"]["span_dda.hex"].update(records=10**12)),
        "files.span_dda.hex: records = 1e+12; more than a vector file may hold"),
    # ---- class B: what was a Python traceback
    scene("scene_nesting_too_deep", 'fov_deg = 45', "fov_deg = " + "[" * 100000 + "]" * 100000,
          "TOML nesting too deep to parse (100,000 brackets in a row)"),
    design("design_nesting_too_deep", "x = " + "{a = " * 50000 + "1" + "}" * 50000, "TOML nesting too deep"),
    mesh("mesh_index_1e20", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 100000000000000000000\n",
         "bad.obj:4: face index 100000000000000000000 out of range"),
    mesh("mesh_normal_index_1e20", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//-100000000000000000000\n",
         "bad.obj:5: normal index -100000000000000000000 out of range"),
    Case("space_constraint_divides_by_zero", ["sweep", "s.toml", "--out", "out"],
         ("s.toml: constraints[0]", "cannot be evaluated at dda_frac_bits = 24", "ZeroDivisionError"),
         {"s.toml": '[space]\nscenes = ["quad"]\n[axes]\ndda_frac_bits = [20, 24]\n[[constraints]]\n'
                    'expr = "1 / (dda_frac_bits - 24) > 0"\n'}),
    Case("space_constraint_string_against_number", ["sweep", "s.toml", "--out", "out"],
         ("s.toml: constraints[0]", "norm_method = 'lut_nr'", "TypeError"),
         {"s.toml": '[space]\nscenes = ["quad"]\n[axes]\ndda_frac_bits = [20, 24]\n[[constraints]]\n'
                    'expr = "norm_method > 3"\n'}),
    Case("space_constraint_huge_string", ["sweep", "s.toml", "--out", "out"],
         ("s.toml: constraints[0]", "constant 10000000000000000"),
         {"s.toml": '[space]\nscenes = ["quad"]\n[axes]\ndda_frac_bits = [20, 24]\n[[constraints]]\n'
                    'expr = "dda_frac_bits * 10000000000000000 > 1"\n'}),
    Case("space_base_is_a_number", ["sweep", "s.toml", "--out", "out"], ("s.toml: base = 3; expected a table",),
         {"s.toml": 'base = 3\n[space]\nscenes = ["quad"]\n[axes]\ndda_frac_bits = [20, 24]\n'}),
    Case("space_axes_is_a_list", ["sweep", "s.toml", "--out", "out"], ("s.toml: axes = [1]; expected a table",),
         {"s.toml": 'axes = [1]\n[space]\nscenes = ["quad"]\n'}),
    Case("space_constraints_is_a_string", ["sweep", "s.toml", "--out", "out"],
         ("s.toml: constraints = 'x'; expected an array of tables",),
         {"s.toml": 'constraints = "x"\n[space]\nscenes = ["quad"]\n[axes]\ndda_frac_bits = [20, 24]\n'}),
    # ---- class C: messages that named no file or key
    scene("scene_width_beyond_the_model", "width = 32", "width = 16384", "scene.toml:3", "image.width",
          "out of range [1, 8192]"),
    scene("scene_mesh_name_too_long", 'mesh = "tri.obj"', 'mesh = "' + "m" * 300 + '.obj"', "objects[0].mesh",
          "File name too long", "304 characters"),
    Case("space_not_utf8", ["sweep", "s.toml", "--out", "out"], ("s.toml: line 2: not UTF-8 text (byte 0xe9)",),
         {"s.toml": b'[space]\nscenes = ["qu\xe9ad"]\n'}),
    cli("cli_budget_bad_number", ["fit", "quad", "--budget", "max_abs_lsb<=1e", "--out", "f.toml"],
        "budget: 'max_abs_lsb<=1e': '1e' is not a finite number"),
    # ---- class D: accepted though wrong
    mesh("mesh_number_with_underscore", "v 0 0 0\nv 1_0 0 0\nv 0 1 0\nf 1 2 3\n", "bad.obj:2: bad number '1_0'"),
    mesh("mesh_index_with_underscore", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0_3\n", "bad.obj:4: bad number in face vertex '0_3'"),
    mesh("mesh_non_ascii_digit", "v 0 0 0\nv \uff11 0 0\nv 0 1 0\nf 1 2 3\n", "bad.obj:2: bad number"),
    Case("ply_negative_list_count", ["render", "scene.toml", "--out", "out"],
         ("scene.toml", "objects[0].mesh", "element 'face' row 0", "a negative list count"),
         {"scene.toml": edit('mesh = "tri.obj"', 'mesh = "neg.ply"'), "neg.ply": NEG_PLY}),
    vec("vec_manifest_hex_number", _replace_text("manifest.json", '"format_version": 2', '"format_version": 0x2'),
        "vec/manifest.json: not valid JSON", "bad number (JSON numbers are decimal"),
    vec("vec_manifest_leading_zero", _replace_text("manifest.json", '"format_version": 2', '"format_version": 02'),
        "vec/manifest.json: not valid JSON", "bad number"),
    vec("vec_manifest_nul_in_a_key", _replace_text("manifest.json", '"seed":', '"seed\\u0000x":'),
        "vec/manifest.json: not valid JSON", "(a NUL character) in a string"),
    vec("vec_manifest_bad_hex_escape", _replace_text("manifest.json", '"seed":', '"se\\u00zzed":'),
        "vec/manifest.json: not valid JSON", "bad hex digit"),
    cli("cli_budget_no_condition", ["fit", "quad", "--budget", " , ", "--out", "f.toml"],
        "budget: ' , ' has no condition"),

]


def snapshot(root: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None) for p in sorted(root.rglob("*"))}


def prepare(case: Case, tmp: Path) -> None:
    for name, content in case.files.items():
        if isinstance(content, bytes):
            (tmp / name).write_bytes(content)
        else:
            (tmp / name).write_text(content, encoding="utf-8", errors="surrogateescape")
    if case.sim and case.argv == ["vec"]:
        shutil.copytree(VECTOR_SET, tmp / "vec")
    if case.setup:
        case.setup(tmp / "vec" if case.sim else tmp)
    if case.out_exists:
        (tmp / "out").mkdir()
        (tmp / "out" / "metrics.json").write_text('{"earlier": "run"}\n')


def run(case: Case, tmp: Path) -> subprocess.CompletedProcess:
    cmd = [str(SIM), *case.argv] if case.sim else [sys.executable, "-m", "pyharness", *case.argv]
    return subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, errors="replace", timeout=300)


def test_catalogue_is_large_and_unique():
    ids = [c.id for c in CATALOGUE]
    assert len(ids) == len(set(ids))
    assert len(CATALOGUE) >= 36


@pytest.mark.parametrize("case", CATALOGUE, ids=[c.id for c in CATALOGUE])
def test_bad_input(case: Case, tmp_path: Path):
    prepare(case, tmp_path)
    before = snapshot(tmp_path)
    r = run(case, tmp_path)
    out = r.stdout + r.stderr
    assert r.returncode == 2, f"exit status {r.returncode}\n{out}"
    assert "Traceback" not in out, out
    prefix = "spanfx-sim: " if case.sim else ("spanfx: error: ", "spanfx render: error: ", "spanfx vectors: error: ")
    assert r.stderr.startswith(prefix) or any(line.startswith(prefix) for line in r.stderr.splitlines()), r.stderr
    for w in case.words:
        assert w in r.stderr, f"{w!r} not in the message:\n{r.stderr}"
    assert snapshot(tmp_path) == before, "the run left output behind or changed a file"


def test_base_inputs_are_good(tmp_path: Path):
    """The unedited inputs succeed, so each catalogue failure comes from its one bad edit."""
    (tmp_path / "scene.toml").write_text(BASE_SCENE)
    (tmp_path / "tri.obj").write_text(TRI_OBJ)
    (tmp_path / "d.toml").write_text("dda_frac_bits = 20\n")
    r = subprocess.run([sys.executable, "-m", "pyharness", "render", "scene.toml", "--design", "d.toml",
                        "--out", "out"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out" / "metrics.json").is_file()
    shutil.copytree(VECTOR_SET, tmp_path / "vec")
    r = subprocess.run([str(SIM), "vec"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
