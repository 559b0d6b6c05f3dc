"""Outputs, sweeps and inputs under abuse, by class: nothing lost, nothing half-written, no hang.

Each class is a group of cases run through the real command line (or the function the command
calls, where a kill or a race has to be staged): what the user had stays byte for byte, an
interrupted run leaves no set that looks complete, a second writer is refused, a space that
cannot complete says why, and a space too large is refused before any work.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from pyharness import outset, sweep, vectors
from pyharness.render import render, write_outputs

ROOT = Path(__file__).resolve().parent.parent


def spanfx(*args, cwd=ROOT, umask: int | None = None, timeout=120):
    pre = (lambda: os.umask(umask)) if umask is not None else None
    return subprocess.run([sys.executable, "-m", "pyharness", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, preexec_fn=pre)


def snapshot(d: Path) -> dict:
    return {str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(d.rglob("*"))
            if p.is_file()}


def no_staging(parent: Path):
    return not [p for p in parent.iterdir() if ".spanfx-new-" in p.name or ".spanfx-old-" in p.name]


# ---------------------------------------------------------------------------------------------
# class 1: a directory spanfx did not write is never replaced

@pytest.mark.parametrize("cmd", [
    ["vectors", "quad", "--width", "16", "--height", "16"],
    ["render", "quad", "--width", "16", "--height", "16"],
    ["budget", "quad", "--width", "16", "--height", "16"],
    ["normtable"],
    ["persptable"],
    ["stability"],
])
def test_a_foreign_directory_is_refused_and_kept(tmp_path, cmd):
    mine = tmp_path / "mydata"
    (mine / "sub").mkdir(parents=True)
    (mine / "thesis.tex").write_text("years of work\n")
    (mine / "sub" / "data.bin").write_bytes(os.urandom(64))
    (mine / "metrics.json").write_text("{}\n")  # a name spanfx uses, beside names it does not
    before = snapshot(mine)
    r = spanfx(*cmd, "--out", mine)
    assert r.returncode == 2, r.stderr
    assert "did not write" in r.stderr and str(mine) in r.stderr and "thesis.tex" in r.stderr
    assert "Traceback" not in r.stderr
    assert snapshot(mine) == before and no_staging(tmp_path)


def test_our_own_sets_are_replaced_and_an_empty_directory_taken(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    r = spanfx("render", "quad", "--width", "16", "--height", "16", "--out", empty)
    assert r.returncode == 0, r.stderr and outset.is_complete(empty)
    first = json.loads((empty / ".spanfx-output.json").read_text())
    assert first["kind"] == "render" and "fixed.png" in first["files"]
    r = spanfx("render", "quad", "--width", "20", "--height", "20", "--out", empty)
    assert r.returncode == 0, r.stderr
    assert json.loads((empty / "metrics.json").read_text())["design"]["width"] == 20
    # a set from before the completion record: only files render writes, so ours
    (empty / ".spanfx-output.json").unlink()
    r = spanfx("render", "quad", "--width", "16", "--height", "16", "--out", empty)
    assert r.returncode == 0, r.stderr and no_staging(tmp_path)


# ---------------------------------------------------------------------------------------------
# class 2: an interrupted write leaves the old set whole, never a mixed one

@pytest.fixture(scope="module")
def quad16():
    return render("quad", {}, 16, 16), render("quad", {"out_bits": 10}, 16, 16)


def test_a_render_killed_mid_set_leaves_the_old_set(tmp_path, quad16, monkeypatch):
    f, g = quad16
    out = tmp_path / "r"
    write_outputs(f, out)
    before = snapshot(out)

    from pyharness import images

    real = images.write_exr

    def killed(*a, **k):  # after fixed.png, before the rest: the point a signal would hit
        real(*a, **k)
        raise KeyboardInterrupt

    monkeypatch.setattr(images, "write_exr", killed)
    with pytest.raises(KeyboardInterrupt):
        write_outputs(g, out)
    assert snapshot(out) == before and outset.is_complete(out) and no_staging(tmp_path)


@pytest.mark.parametrize("exchange", [True, False])
def test_the_swap_replaces_the_whole_set(tmp_path, quad16, monkeypatch, exchange):
    f, g = quad16
    out = tmp_path / "r"
    write_outputs(f, out)
    (out / "gouraud.png").write_bytes(b"from an older run")  # a file the new set does not have
    if not exchange:
        monkeypatch.setattr(outset, "_exchange", lambda a, b: False)
    write_outputs(g, out)
    assert json.loads((out / "metrics.json").read_text())["design"]["out_bits"] == 10
    assert not (out / "gouraud.png").exists() and no_staging(tmp_path)


def test_a_vector_set_is_never_missing(tmp_path, monkeypatch):
    out = tmp_path / "v"
    vectors.write("quad", {}, out, 8, 8)
    before = snapshot(out)
    # a kill at the swap: with the exchange there is no moment without the target
    calls = []
    real = outset._exchange

    def spy(a, b):
        calls.append(b.exists())
        return real(a, b)

    monkeypatch.setattr(outset, "_exchange", spy)
    vectors.write("quad", {}, out, 8, 8)
    assert calls == [True] and outset.is_complete(out)
    assert {k: v for k, v in snapshot(out).items() if k != ".spanfx-output.json"} == \
        {k: v for k, v in before.items() if k != ".spanfx-output.json"}


# ---------------------------------------------------------------------------------------------
# class 3: modes follow the umask

@pytest.mark.parametrize("umask,fmode,dmode", [(0o022, 0o644, 0o755), (0o077, 0o600, 0o700), (0o002, 0o664, 0o775)])
def test_output_modes_follow_the_umask(tmp_path, umask, fmode, dmode):
    for cmd, out in ((["render", "quad", "--width", "16", "--height", "16"], tmp_path / "r"),
                     (["vectors", "quad", "--width", "8", "--height", "8"], tmp_path / "v")):
        r = spanfx(*cmd, "--out", out, umask=umask)
        assert r.returncode == 0, r.stderr
        assert stat.S_IMODE(out.stat().st_mode) == dmode, cmd
        for p in out.iterdir():
            assert stat.S_IMODE(p.stat().st_mode) == fmode, (cmd, p.name)


# ---------------------------------------------------------------------------------------------
# class 4: fit checks its output before the search and never loses the result

def test_fit_refuses_a_directory_or_a_foreign_file_before_the_search(tmp_path):
    d = tmp_path / "adir"
    d.mkdir()
    r = spanfx("fit", "quad", "--budget", "max_abs_lsb<=2", "--out", d)
    assert r.returncode == 2 and "is a directory" in r.stderr and ".. " not in r.stderr  # no progress: no work
    mine = tmp_path / "notes.toml"
    mine.write_text("# my own design notes\nout_bits = 8\n")
    r = spanfx("fit", "quad", "--budget", "max_abs_lsb<=2", "--out", mine)
    assert r.returncode == 2 and "not written by spanfx fit" in r.stderr
    assert mine.read_text() == "# my own design notes\nout_bits = 8\n"
    blocked = tmp_path / "afile"
    blocked.write_text("x")
    r = spanfx("fit", "quad", "--budget", "max_abs_lsb<=2", "--out", blocked / "d.toml")
    assert r.returncode == 2 and "is not a directory" in r.stderr


def test_fit_keeps_a_finished_result_when_the_write_fails(tmp_path, monkeypatch):
    from pyharness import cli

    monkeypatch.setattr(sweep, "fit", lambda *a, **k: {"design": {"out_bits": 8}, "evaluations": 1, "method": "m",
                                                       "methods_tried": [], "per_scene": {}, "validation": [],
                                                       "metrics": {"max_abs_lsb": 0, "exact_fraction": 1.0,
                                                                   "area_ge": 1.0, "cycles_total": 1}})
    real = sweep.write_design_file
    target = tmp_path / "d.toml"

    def failing(d, path, about=None):
        if Path(path) == target:
            raise OSError(28, "No space left on device")
        real(d, path, about)

    monkeypatch.setattr(sweep, "write_design_file", failing)
    with pytest.raises(OSError, match="the design found is in") as e:
        cli.cmd_fit(cli.build_parser().parse_args(["fit", "quad", "--budget", "max_abs_lsb<=2", "--out",
                                                   str(target)]))
    kept = Path(str(e.value).rsplit(" ", 1)[-1])
    assert kept.read_text().startswith(sweep.FIT_MARKER) and "out_bits = 8" in kept.read_text()
    kept.unlink()


# ---------------------------------------------------------------------------------------------
# class 5: sweeps

def space_file(tmp_path, body: str, name="s.toml") -> Path:
    p = tmp_path / name
    p.write_text('[space]\nscenes = ["quad"]\nwidth = 16\nheight = 16\n' + body)
    return p


def test_a_second_sweep_into_the_same_directory_is_refused(tmp_path):
    sp = space_file(tmp_path, "[axes]\ndda_frac_bits = [20, 24]\n")
    out = tmp_path / "out"
    with sweep.SweepLock(out):
        r = spanfx("sweep", sp, "--out", out, "--workers", "1")
    assert r.returncode == 2 and "another sweep is writing there" in r.stderr and f"pid {os.getpid()}" in r.stderr
    assert not (out / "results.csv").exists()
    r = spanfx("sweep", sp, "--out", out, "--workers", "1")
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("body,why", [
    ('[axes]\ndda_frac_bits = [20, 24]\n[[constraints]]\nexpr = "dda_frac_bits > 100"\n', "dropped by the constraints"),
    ("[axes]\ndda_frac_bits = [20, 24]\n", "SceneError"),
])
def test_a_space_where_nothing_completes_says_why(tmp_path, body, why):
    sp = space_file(tmp_path, body)
    if why == "SceneError":
        sp.write_text(sp.read_text().replace('scenes = ["quad"]', 'scenes = ["no_such_scene"]'))
    out = tmp_path / "out"
    r = spanfx("sweep", sp, "--out", out, "--workers", "1")
    assert r.returncode == 0, r.stderr
    md = (out / "summary.md").read_text()
    assert "No design point completed" in md and why in md, md
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr


@pytest.mark.parametrize("body", [
    "[axes]\n" + "\n".join(f"{k} = {list(range(lo, lo + 10))}" for k, lo in
                           (("dda_frac_bits", 12), ("color_frac_bits", 4), ("normal_dda_frac_bits", 10),
                            ("unit_frac_bits", 6), ("recip_frac_bits", 8), ("shade_frac_bits", 8))) + "\n",
    'sampling = "random"\nsamples = 1000000000\n[axes]\ndda_frac_bits = [20, 24]\n',
])
def test_a_space_too_large_is_refused_before_any_work(tmp_path, body):
    sp = tmp_path / "big.toml"
    head = '[space]\nscenes = ["quad"]\nwidth = 16\nheight = 16\n'
    sp.write_text(head + body if body.startswith("[axes]") else head + body)
    out = tmp_path / "out"
    r = spanfx("sweep", sp, "--out", out, timeout=60)
    assert r.returncode == 2 and "more than the limit" in r.stderr and "--max-points" in r.stderr
    n = 10 ** 6 if body.startswith("[axes]") else 10 ** 9
    assert f"{n:,}" in r.stderr
    assert not out.exists()


def test_max_points_raises_the_limit(tmp_path):
    sp = space_file(tmp_path, "[axes]\ndda_frac_bits = [18, 20, 22, 24]\n")
    r = spanfx("sweep", sp, "--out", tmp_path / "a", "--max-points", "3", "--workers", "1")
    assert r.returncode == 2 and "4 design points" in r.stderr
    r = spanfx("sweep", sp, "--out", tmp_path / "a", "--max-points", "4", "--workers", "1")
    assert r.returncode == 0, r.stderr


def test_a_resume_of_another_space_is_refused_and_restart_begins_again(tmp_path):
    out = tmp_path / "out"
    a = space_file(tmp_path, "[axes]\ndda_frac_bits = [20, 24]\n", "a.toml")
    b = space_file(tmp_path, "[axes]\ncolor_frac_bits = [8, 10, 12]\n", "b.toml")
    assert spanfx("sweep", a, "--out", out, "--workers", "1").returncode == 0
    before = (out / "results.csv").read_bytes()
    r = spanfx("sweep", b, "--out", out, "--workers", "1")
    assert r.returncode == 2 and "another space" in r.stderr and "--restart" in r.stderr and "axes" in r.stderr
    assert (out / "results.csv").read_bytes() == before
    r = spanfx("sweep", b, "--out", out, "--workers", "1", "--restart")
    assert r.returncode == 0, r.stderr
    df = sweep.load_results(out)
    assert len(df) == 3 and set(df["design.color_frac_bits"]) == {8, 10, 12}
    # the same space resumes: nothing to run
    r = spanfx("sweep", b, "--out", out, "--workers", "1")
    assert r.returncode == 0 and "rows already done  3" in r.stdout.replace("rows already done   ", "rows already done  ")


def test_results_from_another_program_are_not_appended_to(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.csv").write_text("a,b,c\n1,2,3\n")
    sp = space_file(tmp_path, "[axes]\ndda_frac_bits = [20, 24]\n")
    r = spanfx("sweep", sp, "--out", out, "--workers", "1")
    assert r.returncode == 2 and "recorded no space identity" in r.stderr
    assert (out / "results.csv").read_text() == "a,b,c\n1,2,3\n"


def test_a_kill_inside_a_quoted_multiline_field_is_not_a_done_row(tmp_path):
    p = tmp_path / "results.csv"
    cols = sweep.columns()
    row = {c: "" for c in cols}
    good = dict(row, point_id="p1", scene="quad", status="ok")
    import csv
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    w.writerow(good)
    whole = buf.getvalue()
    w.writerow(dict(row, point_id="p2", scene="quad", status="failed", error="line one\nline two"))
    text = buf.getvalue()
    cut = text.index("line two")  # killed after the quoted field's newline, mid-record
    p.write_text(text[:cut])
    assert sweep.read_done(p) == {("p1", "quad")}
    assert p.read_text() == whole
    # a record of another width (another program's row) ends what counts
    p.write_text(whole + "x,y\n" + whole.split("\n", 1)[1])
    assert sweep.read_done(p) == {("p1", "quad")} and p.read_text() == whole


def test_rows_are_written_one_line_each(tmp_path):
    app = sweep.Appender(tmp_path / "results.csv")
    app.add([{"point_id": "p", "scene": "s", "status": "failed", "error": "a\nb\r\nc"}])
    app.close()
    lines = (tmp_path / "results.csv").read_text().splitlines()
    assert len(lines) == 2 and "a / b / c" in lines[1]


# ---------------------------------------------------------------------------------------------
# class 6: inputs refused though valid, and shapes drawn wrong without a word

TRI_SCENE = """\
[image]
width = 48
height = 48
[camera]
position = [0, 0, 3]
target = [0, 0, 0]
fov_deg = 45
[[lights]]
direction = DIRECTION
[[materials]]
name = "white"
diffuse = [0.8, 0.8, 0.8]
[[objects]]
mesh = "MESH"
material = "white"
shading = "gouraud"
normals = "area"
"""


def _scene(tmp_path, name, obj_text, direction="[0, 0, -1]"):
    (tmp_path / f"{name}.obj").write_text(obj_text)
    p = tmp_path / f"{name}.toml"
    p.write_text(TRI_SCENE.replace("MESH", f"{name}.obj").replace("DIRECTION", direction))
    return p


TRI = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n"


def test_a_tiny_light_direction_is_a_direction(tmp_path):
    a = render(str(_scene(tmp_path, "a", TRI, "[0, 0, -1]")))
    b = render(str(_scene(tmp_path, "b", TRI, "[0, 0, -1e-200]")))
    c = render(str(_scene(tmp_path, "c", TRI, "[1e-300, 0, -1e-300]")))
    d = render(str(_scene(tmp_path, "d", TRI, "[1, 0, -1]")))
    assert (a.model_rgb == b.model_rgb).all() and (c.model_rgb == d.model_rgb).all()
    assert not (a.model_rgb == d.model_rgb).all()
    r = spanfx("render", _scene(tmp_path, "z", TRI, "[0, 0, 0]"), "--out", tmp_path / "o")
    assert r.returncode == 2 and "lights[0].direction: expected a non-zero vector" in r.stderr


def test_a_design_is_checked_against_the_frame_it_renders(tmp_path):
    d = tmp_path / "d.toml"
    d.write_text("coord_int_bits = 8\n")
    r = spanfx("render", "quad", "--design", d, "--width", "16", "--height", "16", "--out", tmp_path / "a")
    assert r.returncode == 0, r.stderr
    r = spanfx("render", "quad", "--design", d, "--width", "256", "--height", "256", "--out", tmp_path / "b")
    assert r.returncode == 2 and "d.toml at 256x256" in r.stderr and "coord_int_bits" in r.stderr


def _star(n=5, r_in=0.4, plane=None):
    import math

    import numpy as np

    pts = []
    for k in range(2 * n):
        r = 1.0 if k % 2 == 0 else r_in
        a = math.pi / 2 + k * math.pi / n
        pts.append((r * math.cos(a), r * math.sin(a), 0.0))
    P = np.array(pts)
    return P if plane is None else P @ plane.T


def test_a_concave_face_keeps_its_shape(tmp_path):
    import numpy as np

    from pyharness.mesh import triangulate

    # the 10-point star as one face, in the z = 0 plane and turned into an arbitrary one
    R = np.linalg.qr(np.random.default_rng(7).normal(size=(3, 3)))[0]
    for P in (_star(), _star(plane=R), _star(7, 0.2)):
        n = len(P)
        tris, face = triangulate(np.array([0, n]), np.arange(n), P)
        assert len(tris) == n - 2 and (face == 0).all()
        # every triangle inside the star: its centroid is, and the areas add up to the star's
        nrm = np.cross(P[1] - P[0], P[2] - P[0])
        nrm /= np.linalg.norm(nrm)
        u = P[1] - P[0]
        u /= np.linalg.norm(u)
        v = np.cross(nrm, u)
        xy = np.stack([(P - P[0]) @ u, (P - P[0]) @ v], axis=1)
        area = lambda q: 0.5 * ((q[1, 0] - q[0, 0]) * (q[2, 1] - q[0, 1]) - (q[2, 0] - q[0, 0]) * (q[1, 1] - q[0, 1]))
        poly = 0.5 * sum(xy[i, 0] * xy[(i + 1) % n, 1] - xy[(i + 1) % n, 0] * xy[i, 1] for i in range(n))
        tri_areas = [area(xy[t]) for t in tris]
        assert all(a * poly > 0 for a in tri_areas) and abs(sum(tri_areas) - poly) < 1e-9 * abs(poly)
    # end to end: the star as one face covers exactly what the star as ten triangles around its
    # centre does (a triangulation correct by construction), and not what its fan would
    P = _star()
    verts = "".join(f"v {x:.9f} {y:.9f} 0\n" for x, y, _ in P)
    one = render(str(_scene(tmp_path, "one", verts + "f " + " ".join(str(i + 1) for i in range(10)) + "\n")))
    ring = verts + "v 0 0 0\n" + "".join(f"f 11 {i + 1} {(i + 1) % 10 + 1}\n" for i in range(10))
    ten = render(str(_scene(tmp_path, "ten", ring)))
    fan = verts + "".join(f"f 1 {i + 1} {i + 2}\n" for i in range(1, 9))
    fanned = render(str(_scene(tmp_path, "fan", fan)))
    cov = lambda f: f.model_id >= 0
    assert (cov(one) == cov(ten)).all() and cov(one).sum() > 100
    assert (cov(fanned) != cov(ten)).any()
