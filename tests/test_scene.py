"""Tests for pyharness.scene: loading, defaults, strict validation, built-in scenes."""

from pathlib import Path

import numpy as np
import pytest

from pyharness.geometry import screen_primitives
from pyharness.scene import (
    Camera,
    Light,
    Material,
    Scene,
    SceneError,
    builtin_scenes,
    load_scene,
    object_mesh,
)

MINIMAL = """
[image]
width = 64
height = 48
[camera]
position = [0, 0, 4]
target = [0, 0, 0]
[[lights]]
[[objects]]
shape = "quad"
"""

FULL = """
description = "full"
[image]
width = 320
height = 200
[camera]
position = [0, 3, 8]
target = [0, 1, 0]
up = [0, 1, 0]
fov_deg = 40
near = 0.1
far = 100
[ambient]
color = [0.1, 0.1, 0.1]
[[lights]]
direction = [-0.5, -1, -0.6]
color = [1, 1, 1]
intensity = 1.0
[[lights]]
direction = [1, 0, 0]
color = [0.5, 0.2, 0.1]
intensity = 0.5
[[materials]]
name = "porcelain"
ambient = [0.2, 0.25, 0.8]
diffuse = [0.2, 0.3, 0.85]
specular = [0.5, 0.5, 0.5]
shininess = 32
[[objects]]
mesh = "tri.obj"
material = "porcelain"
translate = [0, 0, 0]
rotate_deg = [0, 30, 0]
scale = 2.0
shading = "flat"
normals = "angle"
keep_polygons = false
[[objects]]
shape = "sphere"
shape_args = { segments = 12, rings = 6, radius = 0.5 }
scale = [1, 2, 3]
shading = "phong"
keep_polygons = true
"""

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def write(tmp_path, text, name="myscene.toml"):
    p = tmp_path / name
    p.write_text(text)
    (tmp_path / "tri.obj").write_text(TRI)
    return p


def scene_error(tmp_path, text, name="myscene.toml") -> str:
    p = write(tmp_path, text, name)
    with pytest.raises(SceneError) as ei:
        load_scene(p)
    assert isinstance(ei.value, ValueError)
    msg = str(ei.value)
    assert name in msg, msg
    return msg


# ---------------------------------------------------------------------------
# loading and defaults


def test_minimal_scene_defaults(tmp_path):
    s = load_scene(write(tmp_path, MINIMAL))
    assert isinstance(s, Scene)
    assert s.name == "myscene" and s.description == ""
    assert (s.width, s.height) == (64, 48)
    assert s.camera == Camera(position=(0, 0, 4), target=(0, 0, 0), up=(0, 1, 0), fov_deg=45.0, near=0.1, far=100.0)
    assert s.ambient_light == (0.0, 0.0, 0.0)
    assert s.lights == [Light()]
    (o,) = s.objects
    assert o.mesh is None and o.shape == "quad" and o.shape_args == {"size": 2.0, "tilt_deg": 0.0}
    assert o.shading == "gouraud" and o.normals == "area" and o.keep_polygons is False
    assert o.translate == (0, 0, 0) and o.rotate_deg == (0, 0, 0) and o.scale == (1, 1, 1)
    assert isinstance(o.material, Material)


def test_full_scene(tmp_path):
    s = load_scene(write(tmp_path, FULL))
    assert s.description == "full"
    assert s.camera.fov_deg == 40 and s.camera.far == 100
    assert s.ambient_light == (0.1, 0.1, 0.1)
    assert len(s.lights) == 2 and s.lights[1].intensity == 0.5 and s.lights[1].color == (0.5, 0.2, 0.1)
    a, b = s.objects
    assert Path(a.mesh) == (tmp_path / "tri.obj").resolve()  # relative to the scene file
    assert a.material == Material((0.2, 0.25, 0.8), (0.2, 0.3, 0.85), (0.5, 0.5, 0.5), 32.0)
    assert a.scale == (2.0, 2.0, 2.0) and a.rotate_deg == (0, 30, 0)
    assert a.shading == "flat" and a.normals == "angle"
    assert b.shape == "sphere" and b.shape_args == {"segments": 12, "rings": 6, "radius": 0.5}
    assert b.scale == (1, 2, 3) and b.shading == "phong" and b.keep_polygons is True
    assert object_mesh(a).face_count == 1
    assert object_mesh(b).face_count == 12 * 6


def test_mesh_path_relative_to_scene_file(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "scenes").mkdir()
    (tmp_path / "meshes" / "t.obj").write_text(TRI)
    text = MINIMAL.replace('shape = "quad"', 'mesh = "../meshes/t.obj"')
    p = tmp_path / "scenes" / "s.toml"
    p.write_text(text)
    s = load_scene(str(p))
    assert Path(s.objects[0].mesh) == (tmp_path / "meshes" / "t.obj").resolve()


def test_builtin_mesh_reference(tmp_path):
    s = load_scene(write(tmp_path, MINIMAL.replace('shape = "quad"', 'mesh = "builtin:teapot"')))
    assert Path(s.objects[0].mesh).name == "teapot.obj"
    assert object_mesh(s.objects[0]).face_count == 6320
    msg = scene_error(tmp_path, MINIMAL.replace('shape = "quad"', 'mesh = "builtin:kettle"'))
    assert "objects[0].mesh" in msg and "builtin:teapot" in msg


# ---------------------------------------------------------------------------
# errors


def test_toml_syntax_error(tmp_path):
    msg = scene_error(tmp_path, MINIMAL.replace("width = 64", "width = = 64"))
    assert "line 3" in msg


def test_unknown_top_level_key(tmp_path):
    msg = scene_error(tmp_path, "colour = 3\n" + MINIMAL)
    assert "colour" in msg and "unknown key" in msg
    assert "image" in msg and "objects" in msg  # lists the allowed keys


def test_unknown_key_in_lights(tmp_path):
    text = MINIMAL.replace("[[lights]]", "[[lights]]\n[[lights]]\ncolour = [1, 1, 1]")
    msg = scene_error(tmp_path, text)
    assert "lights[1].colour" in msg and "direction, color, intensity" in msg


@pytest.mark.parametrize(
    "old,new,key,fragment",
    [
        ("width = 64", 'width = "big"', "image.width", "integer"),
        ("width = 64", "width = 64.0", "image.width", "integer"),
        ("width = 64", "width = 0", "image.width", "positive"),
        ("height = 48", "height = -4", "image.height", "positive"),
        ("[[lights]]\n", "[[lights]]\ndirection = [1, 2]\n", "lights[0].direction", "expected 3 numbers, got 2"),
        ("[[lights]]\n", "[[lights]]\ndirection = [0, 0, 0]\n", "lights[0].direction", "non-zero"),
        ("[[lights]]\n", "[[lights]]\nintensity = -1\n", "lights[0].intensity", ">= 0"),
        ("[[lights]]\n", "[[lights]]\ncolor = [1, nan, 1]\n", "lights[0].color[1]", "finite"),
        ("[[lights]]\n", "[[lights]]\ncolor = [1, -1, 1]\n", "lights[0].color", "non-negative"),
        ("[[lights]]\n", "[[lights]]\nintensity = inf\n", "lights[0].intensity", "finite"),
        ("target = [0, 0, 0]", "target = [0, 0, 0]\nfov_deg = 0", "camera.fov_deg", "positive"),
        ("target = [0, 0, 0]", "target = [0, 0, 0]\nfov_deg = 180", "camera.fov_deg", "180"),
        ("target = [0, 0, 0]", "target = [0, 0, 0]\nnear = 5\nfar = 1", "camera.far", "greater"),
        ("target = [0, 0, 0]", "target = [0, 0, 0]\nup = [0, 0, 1]", "camera.up", "parallel"),
        ("target = [0, 0, 0]", "target = [0, 0, 4]", "camera.target", "different"),
        ("target = [0, 0, 0]", "target = [0, 0, true]", "camera.target[2]", "number"),
        ("target = [0, 0, 0]", "target = 0", "camera.target", "3 numbers"),
        ('shape = "quad"', 'shape = "quad"\nshading = "toon"', "objects[0].shading", "'flat', 'gouraud', 'phong'"),
        ('shape = "quad"', 'shape = "quad"\nnormals = "magic"', "objects[0].normals", "'file'"),
        ('shape = "quad"', 'shape = "dodecahedron"', "objects[0].shape", "'sphere', 'quad'"),
        ('shape = "quad"', 'shape = "quad"\nshape_args = { sides = 4 }', "objects[0].shape_args.sides", "size"),
        ('shape = "quad"', 'shape = "quad"\nshape_args = { size = -1 }', "objects[0].shape_args.size", "positive"),
        ('shape = "quad"', 'shape = "sphere"\nshape_args = { rings = 1 }', "objects[0].shape_args.rings", ">= 2"),
        ('shape = "quad"', 'shape = "sphere"\nshape_args = { segments = 8.5 }', "objects[0].shape_args.segments", "integer"),
        ('shape = "quad"', 'shape = "quad"\nmesh = "tri.obj"', "objects[0].mesh", "exactly one"),
        ('shape = "quad"', 'keep_polygons = true', "objects[0].mesh", "exactly one"),
        ('shape = "quad"', 'mesh = "nope.obj"', "objects[0].mesh", "not found"),
        ('shape = "quad"', 'shape = "quad"\nmaterial = "gold"', "objects[0].material", "unknown material"),
        ('shape = "quad"', 'shape = "quad"\nscale = 0', "objects[0].scale", "non-zero"),
        ('shape = "quad"', 'shape = "quad"\nscale = "big"', "objects[0].scale", "a number or 3 numbers"),
        ('shape = "quad"', 'shape = "quad"\nkeep_polygons = 1', "objects[0].keep_polygons", "true or false"),
        ('shape = "quad"', 'shape = "quad"\nrotate_deg = [0, 0, nan]', "objects[0].rotate_deg[2]", "finite"),
        ('shape = "quad"', 'shape = "quad"\ncolor = [1, 1, 1]', "objects[0].color", "unknown key"),
        ("[[lights]]\n", "[[lights]]\n[[materials]]\nname = \"m\"\nshininess = 0.5\n", "materials[0].shininess", ">= 1"),
        ("[[lights]]\n", "[[lights]]\n[[materials]]\nshininess = 8\n", "materials[0].name", "missing"),
        ("[[lights]]\n", "[[lights]]\n[[materials]]\nname = \"m\"\n[[materials]]\nname = \"m\"\n", "materials[1].name", "twice"),
        ("[image]\nwidth = 64\nheight = 48\n", "", "image", "missing"),
        ("[image]\nwidth = 64\nheight = 48\n", "image = 3\n", "image", "table"),
    ],
)
def test_validation_errors(tmp_path, old, new, key, fragment):
    assert old in MINIMAL
    msg = scene_error(tmp_path, MINIMAL.replace(old, new, 1))
    assert f": {key}:" in msg, msg
    assert fragment in msg, msg


@pytest.mark.parametrize(
    "top,key,fragment",
    [
        ("lights = []", "lights", "at least one"),
        ("lights = [1, 2]", "lights", "array of tables"),
        ("objects = []", "objects", "at least one"),
        ("description = 5", "description", "string"),
    ],
)
def test_top_level_value_errors(tmp_path, top, key, fragment):
    text = top + "\n" + MINIMAL
    name = top.split()[0]
    if name in ("lights", "objects"):
        text = text.replace(f"[[{name}]]\n", "", 1).replace('shape = "quad"\n', "" if name == "objects" else 'shape = "quad"\n')
    msg = scene_error(tmp_path, text)
    assert f": {key}:" in msg, msg
    assert fragment in msg, msg


def test_vector_length_message_exact(tmp_path):
    text = MINIMAL.replace("[[lights]]\n", "[[lights]]\n[[lights]]\ndirection = [-0.5, -1]\n")
    p = write(tmp_path, text)
    with pytest.raises(SceneError) as ei:
        load_scene(str(p))
    assert str(ei.value).endswith("myscene.toml: lights[1].direction: expected 3 numbers, got 2")


def test_missing_scene_file(tmp_path):
    with pytest.raises(SceneError, match="nothere.toml"):
        load_scene(tmp_path / "nothere.toml")


def test_unknown_builtin_name():
    with pytest.raises(SceneError, match="teapot"):  # lists what exists
        load_scene("no_such_scene")


def test_file_normals_require_mesh_normals(tmp_path):
    s = load_scene(write(tmp_path, MINIMAL.replace('shape = "quad"', 'mesh = "tri.obj"\nnormals = "file"')))
    with pytest.raises(SceneError, match=r"myscene\.toml: objects\[0\]\.normals"):
        screen_primitives(s)


# ---------------------------------------------------------------------------
# built-in scenes


def test_builtin_list():
    lst = builtin_scenes()
    names = [n for n, _ in lst]
    assert names == sorted(names)
    assert {"teapot", "teapot_flat", "sphere", "quad"} <= set(names)
    assert all(isinstance(d, str) and d for _, d in lst)


@pytest.mark.parametrize("name", [n for n, _ in builtin_scenes()])
def test_every_builtin_loads_and_builds(name):
    s = load_scene(name)
    assert s.name == name
    assert s.path is not None and s.path.parent.name == "scenes"
    sp = screen_primitives(s)
    assert sp.stats["prims_out"] > 0
    assert sp.stats["culled_outside"] == 0 and sp.stats["culled_near"] == 0
    assert np.all((sp.x >= 0) & (sp.x <= s.width) & (sp.y >= 0) & (sp.y <= s.height))
    assert np.all(np.isfinite(sp.color)) and np.all(sp.color >= 0)


def test_builtin_teapot_properties():
    t = load_scene("teapot")
    assert (t.width, t.height) == (1280, 720)
    assert len(t.lights) == 1
    (o,) = t.objects
    assert Path(o.mesh).name == "teapot.obj" and o.shading == "gouraud"
    m = o.material
    assert m.diffuse[2] > m.diffuse[0] and m.diffuse[2] > m.diffuse[1]  # bluish
    assert min(m.specular) > 0.2 and m.shininess > 1
    f = load_scene("teapot_flat")
    assert f.objects[0].shading == "flat"
    assert f.camera == t.camera and f.objects[0].material == m
    sp = screen_primitives(t)
    # fills most of the image
    assert np.ptp(sp.x) > 0.6 * t.width and np.ptp(sp.y) > 0.6 * t.height
    # a visible specular highlight: some vertices are much brighter than diffuse alone allows
    diffuse_max = np.asarray(m.ambient) * t.ambient_light + np.asarray(m.diffuse)
    assert np.any(np.all(sp.color > diffuse_max + 0.3, axis=1))


def test_builtin_sphere_and_quad():
    s = load_scene("sphere")
    assert (s.width, s.height) == (640, 480)
    assert s.objects[0].shape_args["segments"] == 24 and s.objects[0].shape_args["rings"] == 12
    sp = screen_primitives(s)
    frac = np.ptp(sp.y) / s.height
    assert 0.5 < frac < 0.75
    q = load_scene("quad")
    assert (q.width, q.height) == (256, 256)
    sp = screen_primitives(q)
    assert sp.stats["prims_out"] == 2 and np.all(np.diff(sp.prim_offsets) == 3)
    assert np.all(sp.prim_shading == 1)
    lum = sp.color.mean(axis=1)
    assert lum.max() - lum.min() > 0.5  # a clear ramp
    # the ramp runs along x: brightness increases with x
    assert np.corrcoef(sp.x, lum)[0, 1] > 0.99
