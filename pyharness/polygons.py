"""Polygon helpers of the host: triangulation by ear clipping, and clipping to a box in screen
space.

Ear clipping (:func:`ear_clip`) triangulates a simple polygon, convex or not, into triangles that
cover exactly its area: a fan does that only for a convex polygon (or one fanned from the right
vertex). It works on exact integer coordinates, the position codes the engine sees, so the
decision of what is an ear is the one the engine's coverage makes of the result.

Box clipping (:func:`clip_box`) is Sutherland-Hodgman against the four lines |x| <= g, |y| <= g
in screen space: the guard band of the position format, for hardware without x/y clipping.
Attributes of a new vertex are interpolated linearly in screen space, with the parameter of its
screen position along the edge, so the clipped pieces of a triangle interpolate exactly the
plane the whole triangle had: clipping changes what is sent, never the picture inside the band.
"""

from __future__ import annotations

import numpy as np


def _cross(ax, ay, bx, by, cx, cy) -> int:
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def ear_clip(x, y) -> list[tuple[int, int, int]]:
    """Triangles (indices into x, y, in the polygon's orientation) of the simple polygon with
    vertices x, y (integer codes, exactly; or floats). A polygon that is not simple (self-intersecting after rounding, or
    all collinear) has no ear at some step; the rest is then fanned, which covers what a
    fan covers."""
    n = len(x)
    # integer codes stay exact Python ints; float positions (a mesh face in its plane) stay floats
    x = [v if isinstance(v, float) else int(v) for v in np.asarray(x).tolist()]
    y = [v if isinstance(v, float) else int(v) for v in np.asarray(y).tolist()]
    area2 = sum(x[k] * y[(k + 1) % n] - x[(k + 1) % n] * y[k] for k in range(n))
    sign = 1 if area2 >= 0 else -1
    idx = list(range(n))
    tris = []
    while len(idx) > 3:
        m = len(idx)
        found = -1
        for k in range(m):
            a, b, c = idx[k - 1], idx[k], idx[(k + 1) % m]
            turn = sign * _cross(x[a], y[a], x[b], y[b], x[c], y[c])
            if turn <= 0:
                continue
            inside = False
            for q in idx:
                if q in (a, b, c):
                    continue
                # on or inside the candidate ear: cutting it would cross the outline there
                if (sign * _cross(x[a], y[a], x[b], y[b], x[q], y[q]) >= 0
                        and sign * _cross(x[b], y[b], x[c], y[c], x[q], y[q]) >= 0
                        and sign * _cross(x[c], y[c], x[a], y[a], x[q], y[q]) >= 0):
                    inside = True
                    break
            if not inside:
                found = k
                break
        if found < 0:
            break
        m = len(idx)
        tris.append((idx[found - 1], idx[found], idx[(found + 1) % m]))
        del idx[found]
    for k in range(1, len(idx) - 1):
        tris.append((idx[0], idx[k], idx[k + 1]))
    return tris


def clip_box(px: np.ndarray, py: np.ndarray, g: float) -> np.ndarray:
    """Sutherland-Hodgman clipping of one polygon (screen positions in order) to |x|, |y| <= g.

    Returns the weights (m, n) of the m output vertices over the n input vertices: any
    per-vertex attribute v of the clipped polygon is ``weights @ v`` (a kept input vertex has a
    single 1). Fewer than three rows: nothing of the polygon lies in the box."""
    n = px.size
    w = np.eye(n)
    p = np.stack([np.asarray(px, float), np.asarray(py, float)], axis=1)
    for axis, side in ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)):
        m = w.shape[0]
        if m == 0:
            break
        inside = side * p[:, axis] <= g
        nw, np_ = [], []
        for i in range(m):
            j = (i + 1) % m
            if inside[i]:
                nw.append(w[i])
                np_.append(p[i])
            if inside[i] != inside[j]:
                s_ = (side * g - p[i, axis]) / (p[j, axis] - p[i, axis])
                nw.append((1 - s_) * w[i] + s_ * w[j])
                q = (1 - s_) * p[i] + s_ * p[j]
                q[axis] = side * g  # exactly on the line
                np_.append(q)
        w = np.array(nw).reshape(-1, n)
        p = np.array(np_).reshape(-1, 2)
    if w.shape[0] < 3:
        return np.zeros((0, n))
    return w
