"""The benchmark's peer: Mesa llvmpipe (float, LLVM JIT) drawing the same screen-space stream as
the model, through moderngl, on one thread.

Run as a program (the environment must be set before Mesa loads, so bench.py starts it as a
process): `python bench/peer_gl.py STREAM.npz --serve` draws frames on request (serve), for
bench.py to take turns with the model block by block. A frame is the clear and the draw up to
finish, as the model's frame clears its buffers; the vertex buffer is already uploaded. The
stream's file holds screen positions, z, the per-vertex colours (Gouraud) or normals (Phong),
the materials and the lights.

The shaders do the model's work in float: Gouraud interpolates the colour; Phong interpolates N,
normalises it and evaluates ambient + sum_k D_k max(0, N.L_k) + [N.L_k > 0] S_k max(0, N.H_k)^n
with the stream's lights (the infinite viewer's half vectors). Depth test less, as the model's.
"""

from __future__ import annotations

import json
import os
import sys
import time

os.environ.setdefault("LP_NUM_THREADS", "1")        # llvmpipe's rasterizer threads: one
os.environ.setdefault("GALLIUM_DRIVER", "llvmpipe")
os.environ.setdefault("LIBGL_ALWAYS_SOFTWARE", "1")

import numpy as np  # noqa: E402

VERT = """
#version 330
in vec2 pos; in float z; in vec3 attr; in float mat;
out vec3 v_attr; flat out int v_mat;
uniform vec2 size;
void main() {
    gl_Position = vec4(pos.x / size.x * 2.0 - 1.0, 1.0 - pos.y / size.y * 2.0, z * 2.0 - 1.0, 1.0);
    v_attr = attr; v_mat = int(mat);
}
"""
FRAG_GOURAUD = """
#version 330
in vec3 v_attr; flat in int v_mat; out vec4 color;
void main() { color = vec4(clamp(v_attr, 0.0, 1.0), 1.0); }
"""
FRAG_PHONG = """
#version 330
#define K {K}
#define M {M}
in vec3 v_attr; flat in int v_mat; out vec4 color;
uniform vec3 L[K]; uniform vec3 Hh[K];
uniform vec3 amb[M]; uniform vec3 dif[M * K]; uniform vec3 spe[M * K]; uniform float shin[M];
void main() {
    vec3 n = normalize(v_attr);
    vec3 c = amb[v_mat];
    for (int k = 0; k < K; k++) {
        float d = dot(n, L[k]);
        if (d > 0.0) {
            c += dif[v_mat * K + k] * d + spe[v_mat * K + k] * pow(max(0.0, dot(n, Hh[k])), shin[v_mat]);
        }
    }
    color = vec4(clamp(c, 0.0, 1.0), 1.0);
}
"""


def triangles(offsets: np.ndarray) -> np.ndarray:
    """Vertex indices of every primitive fanned into triangles (the stream's polygons are convex)."""
    idx = []
    for p in range(offsets.size - 1):
        a, b = int(offsets[p]), int(offsets[p + 1])
        for k in range(a + 1, b - 1):
            idx += [a, k, k + 1]
    return np.array(idx, np.int64)


class Peer:
    """The stream set up for drawing: the shaders compiled (by a first frame, not timed) and the
    vertex buffer uploaded."""

    def __init__(self, path: str):
        import moderngl

        s = np.load(path)
        W, H = int(s["width"]), int(s["height"])
        phong = bool(s["phong"])
        ctx = moderngl.create_standalone_context(backend="egl")
        K, M = int(s["light_dir"].shape[0]), int(s["mat_ambient"].shape[0])
        frag = FRAG_PHONG.replace("{K}", str(max(K, 1))).replace("{M}", str(max(M, 1))) if phong else FRAG_GOURAUD
        prog = ctx.program(vertex_shader=VERT, fragment_shader=frag)
        prog["size"].value = (float(W), float(H))
        if phong:
            prog["L"].write(np.ascontiguousarray(s["light_dir"], "f4").tobytes())
            prog["Hh"].write(np.ascontiguousarray(s["light_half"], "f4").tobytes())
            prog["amb"].write(np.ascontiguousarray(s["mat_ambient"], "f4").tobytes())
            prog["dif"].write(np.ascontiguousarray(s["mat_diffuse"].reshape(-1, 3), "f4").tobytes())
            prog["spe"].write(np.ascontiguousarray(s["mat_specular"].reshape(-1, 3), "f4").tobytes())
            prog["shin"].write(np.ascontiguousarray(s["mat_shininess"], "f4").tobytes())
        tri = triangles(s["prim_offsets"])
        prim_of_vertex = np.repeat(np.arange(s["prim_offsets"].size - 1), np.diff(s["prim_offsets"]))
        attr = s["normal"] if phong else s["color"]
        data = np.concatenate([s["x"][:, None], s["y"][:, None], s["z"][:, None], attr,
                               s["prim_material"][prim_of_vertex][:, None]], axis=1).astype("f4")[tri]
        vbo = ctx.buffer(np.ascontiguousarray(data).tobytes())
        # the Gouraud shader reads no material: the compiler drops the attribute, so it is skipped
        fmt = [(vbo, "2f 1f 3f 1f", "pos", "z", "attr", "mat")] if phong else [(vbo, "2f 1f 3f 4x", "pos", "z", "attr")]
        self.ctx, self.W, self.H = ctx, W, H
        self.vao = ctx.vertex_array(prog, fmt)
        self.fbo = ctx.framebuffer(color_attachments=[ctx.renderbuffer((W, H))],
                                   depth_attachment=ctx.depth_renderbuffer((W, H)))
        self.fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<"
        self.q = ctx.query(samples=True)
        self.mode = moderngl.TRIANGLES
        self.frame()

    def frame(self) -> float:
        """One frame from nothing, as the model's: the clear of colour and depth, then the draw;
        its time in seconds"""
        self.ctx.finish()
        t0 = time.perf_counter()
        self.fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        with self.q:
            self.vao.render(self.mode)
        self.ctx.finish()
        return time.perf_counter() - t0

    def result(self, times: list[float], path: str) -> dict:
        img = np.frombuffer(self.fbo.read(components=3), np.uint8).reshape(self.H, self.W, 3)[::-1]  # rows bottom up
        np.save(path.replace(".npz", ".image.npy"), img)
        return {"seconds": float(np.median(times)), "best_seconds": float(min(times)), "fragments": int(self.q.samples),
                "renderer": self.ctx.info["GL_RENDERER"], "threads": os.environ["LP_NUM_THREADS"]}


def serve(path: str) -> None:
    """Frames on request, for a caller taking turns with the model frame block by frame block:
    a line "N" draws N frames and answers a JSON list of their times; "done" answers a JSON line
    of the median and best frame times over every frame drawn, the fragments that passed the
    depth test (an occlusion query) and the renderer, saves the image beside the stream's file,
    and ends."""
    peer = Peer(path)
    print("ready", flush=True)
    every: list[float] = []
    for line in sys.stdin:
        cmd = line.strip()
        if cmd == "done":
            print(json.dumps(peer.result(every or [peer.frame()], path)), flush=True)
            return
        block = [peer.frame() for _ in range(int(cmd))]
        every += block
        print(json.dumps(block), flush=True)


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[2] != "--serve":
        sys.exit("usage: peer_gl.py STREAM.npz --serve")
    serve(sys.argv[1])
