"""Convex polygons through the harness: quads kept as quads are filled by the scanline
(bilinear) method and match the reference's same definition."""

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pyharness import metrics
from pyharness.render import render
from pyharness.scene import load_scene

ROOT = Path(__file__).resolve().parent.parent

SCENE = """
[image]
width = 96
height = 96
[camera]
position = [0, 0, 3]
target = [0, 0, 0]
[[lights]]
direction = [0.3, -0.2, -1]
[[materials]]
name = "m"
ambient = [0.2, 0.2, 0.2]
diffuse = [0.8, 0.6, 0.4]
specular = [0.5, 0.5, 0.5]
shininess = 20
[[objects]]
shape = "quad"
shape_args = {{ size = 1.6, tilt_deg = 50 }}
rotate_deg = [0, 0, {rot}]
material = "m"
shading = "{shading}"
normals = "file"
keep_polygons = true
"""


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_quad_kept_as_polygon_matches_reference(tmp_path, shading):
    p = tmp_path / "q.toml"
    p.write_text(SCENE.format(rot=30, shading=shading))
    f = render(load_scene(p))
    assert int(np.diff(f.stream.prim_offsets).max()) == 4  # a real quad reached the engine
    e = metrics.shading_error(f.model_rgb, f.model_id, f.ref_rgb, f.ref_id, 8)
    assert e["coverage_mismatch_pixels"] == 0 and e["pixels_covered"] > 2000
    assert e["max_abs_lsb"] <= (2 if shading == "phong" else 1)


def test_vectors_carry_polygons(tmp_path):
    # a kept quad's vectors: its four vertices, its edge chains and a division per span, replayed
    p = tmp_path / "q.toml"
    p.write_text(SCENE.format(rot=30, shading="phong"))
    r = subprocess.run([sys.executable, "-m", "pyharness", "vectors", str(p), "--out", str(tmp_path / "v")],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "v" / "manifest.json").read_text())
    f = m["files"]
    assert f["setup_vertex_in.hex"]["records"] == m["scene"]["primitives"]  # one fourth vertex each
    assert f["poly_edge.hex"]["records"] >= 4 * m["scene"]["primitives"]
    assert f["poly_span.hex"]["records"] > 0 and f["setup_attr_out.hex"]["records"] == 0
    sim = ROOT / "build" / "spanfx-sim"
    r = subprocess.run([str(sim), str(tmp_path / "v")], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    # one span gradient changed: the replay names the polygon unit boundary
    lines = (tmp_path / "v" / "poly_span.hex").read_text().splitlines()
    k = len(lines) // 2
    lines[k] = lines[k][:-1] + ("1" if lines[k][-1] == "0" else "0")
    text = "\n".join(lines) + "\n"
    (tmp_path / "v" / "poly_span.hex").write_text(text)
    m["files"]["poly_span.hex"]["sha256"] = hashlib.sha256(text.encode()).hexdigest()
    (tmp_path / "v" / "manifest.json").write_text(json.dumps(m))
    r = subprocess.run([str(sim), str(tmp_path / "v")], capture_output=True, text=True)
    assert r.returncode == 1 and "MISMATCH poly_span.hex (unit edge_walk)" in r.stdout, r.stdout + r.stderr


TORUS = """
[image]
width = 800
height = 600
[camera]
position = [-0.5337970030005446, -1.1191795927851662, 3.947364163928407]
target = [0, 0, 0]
fov_deg = 50
near = 0.1
far = 20
[ambient]
color = [0.08, 0.08, 0.08]
[[lights]]
direction = [0.3382026066460615, 0.9501641928040132, -1.0]
[[materials]]
name = "m"
ambient = [0.1, 0.5, 0.2]
diffuse = [0.15, 0.6, 0.25]
specular = [0.9, 0.9, 0.9]
shininess = 20
[[objects]]
shape = "torus"
shape_args = { segments = 9, rings = 8 }
material = "m"
rotate_deg = [59.50805819308539, 65.52675358060793, -68.64252480299737]
shading = "phong"
normals = "file"
keep_polygons = true
[[objects]]
shape = "quad_grid"
shape_args = { nx = 4, ny = 3, size = 3.0, jitter = 0.3, tilt_deg = 40 }
material = "m"
translate = [0, 0, -1.5]
rotate_deg = [-30, 20, 0]
shading = "phong"
normals = "file"
keep_polygons = true
"""


def test_kept_polygons_under_perspective_render_with_no_silent_pixel(tmp_path):
    # an edge-on quad of this torus is convex in float and not on its position codes: it is
    # triangulated there, once, instead of being refused by the engine
    from pyharness.render import frame_metrics

    p = tmp_path / "torus.toml"
    p.write_text(TORUS)
    f = render(str(p))
    assert f.geometry_stats["polygons_split"] >= 1
    assert np.any(np.diff(f.stream.prim_offsets) == 4)
    m = frame_metrics(f)
    assert m["silent_error_pixels"] == 0 and m["coverage_mismatch_pixels"] == 0
    assert m["bound"]["pixels_checked"] > 50000
