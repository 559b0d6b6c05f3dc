"""The design's a-priori error bound at every pixel, and the no-silent-error check.

Every unit header in rtl_model/ states its formats, its rounding and its error bound. This module
composes those statements, pixel by pixel, into the largest error the design can make at that
pixel, from the design point, the stream (quantised positions and codes) and the exact shading
inputs the reference reports for each Phong pixel (csrc/spanfx.h, spanfx_reference_info). It
reads nothing the model computes, so a model that breaks its own contract shows up as a pixel
above its bound.

A pixel whose error exceeds its bound must be explained by a counted event of its own primitive
(engine.h, SPANFX_EV_*): an input value outside its boundary format, a gradient or start value
that setup saturated, an adder that wrapped.
Those are the events whose true value lies outside a register's range, so that the clamped or
wrapped value may be anywhere. A normal too short for the normaliser needs no excuse: where N.N
can truncate to zero the bound has no finite value, and such pixels are counted apart. The other counted clamps (the normaliser's registers, the
shader's dot products and sum, the output) move a value toward a range that holds the true one,
which can only shrink the error, so they explain nothing and the bound must hold through them.
Anything else above its bound is a silent error: a bug in the model or in a contract.

The bound, per stage (the budget's stages), with q the rounding error of a narrowing (half an
LSB rounding to nearest, one LSB truncating):
  input      boundary codes of colours, normals, light vectors and material colours
  interp     plane gradients through the reciprocal (relative error rel) and rounded to the
             accumulator (q_g); the start value's prestep (q_g); the exact modular DDA adds
             nothing, so a triangle's pixel at (px, py) is off by dgx |px - x0| + dgy |py - y0|
             + q_g from the plane of its codes (setup.h, edgewalk.h); polygons by the scanline
             terms of polygon.h (edge steps, the per-span reciprocal, the edge offsets)
  normalise  the method's relative error at the pixel's |N| (normalise.h), the truncation of
             N.N, the rounding of N'
  power      the method's error at the pixel's x (power.h), and the slope of x^n times x's error
  shader     the narrowings of N.L and x to the power input, and of the colour sum (shader.h)
  output     the quantiser's rounding (quant.h), and the rounded reference's half LSB
Under interp = perspective (rtl_model/persp.h) a channel's interp stage is instead: the relative
error of each vertex's 1/w code (its weight), times the channel's range over the primitive; the
premultiplied codes' rounding and the DDA's terms of a q and of q, through the division,
(eA + |a| eQ) / (Q - eQ) at the pixel's Q; and the divider's own error (half an LSB; recip's
relative error times |a|, which for a Phong vector is one scale of all its components, a change of
its length that the normaliser's error is then taken over, not of its direction; subdivide's
chord, at most N^2/8 max|a''| and never more than the channel's range, with the DDA terms taken
N pixels further).
The unit normal's error composes the normal's absolute error dN (input and interp) at the
pixel's interpolated length |N| as dN / (|N| - dN) (scaling to a ball of radius min(|N|,
|N_model|) is non-expansive), then the normaliser's relative error. N.L's error is
eN + eL + eN eL for unit-vector errors eN, eL; x's likewise (Blinn), or 2 (dd (1 + eN) + eN) +
eL (Phong's R.V). The specular term is gated by N.L > 0: where the reference's N.L lies within
N.L's error of zero the gate may fall either way, and the bound takes the whole specular term
(such pixels are `gate_pixels`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import design as design_mod

# bits of the per-primitive event mask (rtl_model/engine.h): units by index, then degenerate
UNITS = ("input", "setup", "recip", "edge_walk", "span_dda", "normalise", "shader", "power", "depth", "output",
         "persp")
EV_DEGENERATE = 1 << len(UNITS)
EV_INPUT = 1 << UNITS.index("input")
# the events whose true value lies outside the register: they may explain any error of their
# primitive. A degenerate normal is not among them: it happens only where N.N truncates to zero,
# and there the bound itself has no finite value (the pixels are counted as unbounded)
EXPLAINING = (EV_INPUT | (1 << UNITS.index("setup")) | (1 << UNITS.index("recip")) | (1 << UNITS.index("span_dda"))
              | (1 << UNITS.index("persp")))
POLY_XF = 16  # rtl_model/polygon.h SPANFX_POLY_XF: fraction bits of edge offsets (doubled units)
SILENT_LISTED = 8  # how many silent pixels metrics.json lists


def event_names(mask: int) -> list[str]:
    out = [u for k, u in enumerate(UNITS) if mask & (1 << k)]
    if mask & EV_DEGENERATE:
        out.append("degenerate_normal")
    return out


def q_round(bits: int, mode: str) -> float:
    """The largest error of narrowing to `bits` fraction bits with rounding `mode`."""
    return 2.0 ** -bits if mode == "trunc" else 2.0 ** -(bits + 1)


def recip_rel(d: dict) -> float:
    """Relative error of the reciprocal unit's 1/a (recip.h; the mantissa is at least 2^(rf-1))."""
    rf = d["recip_frac_bits"]
    if d["recip_method"] == "exact":
        return 2.0 ** -rf
    e = 2.0 ** -(d["recip_seed_bits"] + 1) + 2.0 ** -rf
    for _ in range(d["recip_iterations"]):
        e = e * e + 3 * 2.0 ** -rf
    return 2 * (e + 2.0 ** -rf)


def input_events(d: dict, stream) -> np.ndarray:
    """(P,) primitives with a boundary value outside its format (the host quantiser saturated it):
    vertex colours of Gouraud, the flat colour of flat, and the material colours of Phong
    primitives."""
    a = stream.arrays
    cmax = (2.0 ** (d["color_int_bits"] + d["color_frac_bits"]) - 1) / 2.0 ** d["color_frac_bits"]
    out_of = lambda v: (v < 0) | (v > cmax)
    offs = a["prim_offsets"]
    P = offs.size - 1
    shading = a["prim_shading"]
    bad = np.zeros(P, bool)
    if P == 0:
        return bad
    vbad = out_of(a["color"]).any(axis=1).astype(np.int64)
    per_prim = np.add.reduceat(vbad, offs[:-1]) > 0 if vbad.size else np.zeros(P, bool)
    bad |= (shading == 1) & per_prim
    bad |= (shading == 0) & out_of(a["flat_color"]).any(axis=1)
    M = a["mat_ambient"].shape[0]
    if M:
        mbad = out_of(a["mat_ambient"]).any(axis=1)
        mbad |= out_of(a["mat_diffuse"].reshape(M, -1)).any(axis=1) | out_of(a["mat_specular"].reshape(M, -1)).any(axis=1)
        bad |= (shading == 2) & mbad[np.clip(a["prim_material"], 0, M - 1)]
    return bad


@dataclass
class _Interp:
    """Per primitive and channel, the DDA's error terms: a pixel's error is
    c + ax |px - x0| + ay |py - y0| (triangles; polygons have ax = ay = 0)."""

    c: np.ndarray   # (P, C)
    ax: np.ndarray  # (P, C)
    ay: np.ndarray  # (P, C)
    x0: np.ndarray  # (P,) plane origin, pixels
    y0: np.ndarray  # (P,)


def _interp_terms(d: dict, stream, codes: np.ndarray, frac: int, dda_frac: int, dda_int: int) -> _Interp:
    """The interpolation error of channels `codes` (V, C) at boundary fraction bits `frac` in
    accumulators with `dda_frac` fraction bits, in channel units (code / 2^frac)."""
    a = stream.arrays
    offs = a["prim_offsets"]
    P = offs.size - 1
    sizes = np.diff(offs)
    sp = d["subpixel_bits"]
    x = a["xq"].astype(np.float64) / 2.0 ** sp
    y = a["yq"].astype(np.float64) / 2.0 ** sp
    v = codes.astype(np.float64) / 2.0 ** frac
    C = v.shape[1]
    rel = recip_rel(d)
    qg = q_round(dda_frac, d["grad_round"])
    q_start = qg
    c = np.zeros((P, C))
    ax = np.zeros((P, C))
    ay = np.zeros((P, C))
    first = offs[:-1]
    x0, y0 = x[first] if P else np.zeros(0), y[first] if P else np.zeros(0)
    tri = np.nonzero(sizes == 3)[0]
    if tri.size:
        i0 = offs[tri]
        px = np.stack([x[i0], x[i0 + 1], x[i0 + 2]], axis=1)
        py = np.stack([y[i0], y[i0 + 1], y[i0 + 2]], axis=1)
        pv = np.stack([v[i0], v[i0 + 1], v[i0 + 2]], axis=1)  # (T, 3, C)
        dx1, dy1 = px[:, 1] - px[:, 0], py[:, 1] - py[:, 0]
        dx2, dy2 = px[:, 2] - px[:, 0], py[:, 2] - py[:, 0]
        area = dx1 * dy2 - dx2 * dy1
        safe = np.where(area == 0, 1.0, area)[:, None]
        dv1, dv2 = pv[:, 1] - pv[:, 0], pv[:, 2] - pv[:, 0]
        gx = np.abs((dv1 * dy2[:, None] - dv2 * dy1[:, None]) / safe)
        gy = np.abs((dv2 * dx1[:, None] - dv1 * dx2[:, None]) / safe)
        ax[tri] = gx * rel + qg
        ay[tri] = gy * rel + qg
        c[tri] = q_start
        if not d["prestep"]:
            # start values from whole-pixel offsets: the plane shifted by up to half a pixel
            c[tri] += 0.5 * (gx + gy) + ax[tri] + ay[tri]
    poly = np.nonzero(sizes > 3)[0]
    if poly.size:
        # edges k -> k+1 of every polygon
        nxt = np.arange(1, offs[-1] + 1)
        nxt[offs[1:] - 1] = offs[:-1]
        vowner = np.repeat(np.arange(P), sizes)
        sel = np.nonzero(sizes[vowner] > 3)[0]
        slot = np.full(P, -1)
        slot[poly] = np.arange(poly.size)
        owner = slot[vowner[sel]]
        dyp = np.abs(y[nxt[sel]] - y[sel])
        dv = np.abs(v[nxt[sel]] - v[sel])  # (E, C)
        e_edge = dv * rel + qg * dyp[:, None] + q_start
        if not d["prestep"]:
            e_edge += 0.5 * dv / np.maximum(dyp, 2.0 ** -sp)[:, None]
        emax = np.zeros((poly.size, C))
        np.maximum.at(emax, owner, e_edge)
        vmax = np.full((poly.size, C), -np.inf)
        vmin = np.full((poly.size, C), np.inf)
        np.maximum.at(vmax, owner, v[sel])
        np.minimum.at(vmin, owner, v[sel])
        xs = x[sel]
        wmax = np.full(poly.size, -np.inf)
        wmin = np.full(poly.size, np.inf)
        np.maximum.at(wmax, owner, xs)
        np.minimum.at(wmin, owner, xs)
        width = wmax - wmin
        # the span: fL and fR carry the edges' errors (a convex combination across the span);
        # the per-span gradient its reciprocal's error over |fR - fL| and its rounding per
        # pixel; the edge offsets (SPANFX_POLY_XF bits of doubled units) times the register's
        # largest gradient, three times (the start's offset and the width's two)
        d_off = 2.0 ** -(POLY_XF + 1) / 2.0 ** (sp + 1)
        span = (vmax - vmin + 2 * emax) * rel + qg * (width[:, None] + 1) + q_start + 3 * 2.0 ** dda_int * d_off
        c[poly] = emax + span
    return _Interp(c, ax, ay, x0, y0)


def _interp_at(t: _Interp, prim: np.ndarray, px: np.ndarray, py: np.ndarray, reach=0.0) -> np.ndarray:
    """(M, C) error of the channels at pixel centres (px, py) of primitives prim, or anywhere
    within `reach` pixels of them along the row."""
    take = lambda v: np.take(v, prim, axis=0)  # noqa: E731  (np.take: a third of fancy indexing's time)
    out = take(t.ax)
    out *= (np.abs(px - take(t.x0)) + reach)[:, None]
    out += take(t.c)
    dy = take(t.ay)
    dy *= np.abs(py - take(t.y0))[:, None]
    out += dy
    return out


def _per_prim(v: np.ndarray, offs: np.ndarray, op) -> np.ndarray:
    """(P, ...) op.reduceat of per-vertex values over each primitive's vertices."""
    return op.reduceat(v, offs[:-1], axis=0) if offs.size > 1 else np.zeros((0,) + v.shape[1:])


def _triangles(d: dict, stream, prim: np.ndarray):
    """Per pixel: whether its primitive is a triangle, the index of its first vertex (0 for a
    polygon, whose vertices the callers leave alone), and its three vertices' positions in pixels."""
    a = stream.arrays
    offs = a["prim_offsets"]
    sp = 2.0 ** d["subpixel_bits"]
    i0 = offs[prim]
    tri = (offs[prim + 1] - i0) == 3
    j = np.where(tri, i0, 0)
    return tri, j, [a["xq"][j + k] / sp for k in range(3)], [a["yq"][j + k] / sp for k in range(3)]


def _plane(d: dict, stream, prim: np.ndarray, px: np.ndarray, py: np.ndarray, v: np.ndarray):
    """Per pixel of a triangle, the plane through its vertices' values v (V, C) at (px, py) and
    its gradient in x; nan for polygons (their values come from the scanline method)."""
    tri, j, x, y = _triangles(d, stream, prim)
    area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
    safe = np.where(area == 0, 1.0, area)
    w1 = ((px - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (py - y[0])) / safe
    w2 = ((x[1] - x[0]) * (py - y[0]) - (px - x[0]) * (y[1] - y[0])) / safe
    f = [v[j + k] for k in range(3)]
    val = f[0] + w1[:, None] * (f[1] - f[0]) + w2[:, None] * (f[2] - f[0])
    gx = ((f[1] - f[0]) * (y[2] - y[0])[:, None] - (f[2] - f[0]) * (y[1] - y[0])[:, None]) / safe[:, None]
    bad = ~tri | (area == 0)
    return np.where(bad[:, None], np.nan, val), np.where(bad[:, None], np.nan, gx)


def _row_width(d: dict, stream, prim: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Per pixel, the width in pixels of its triangle at the pixel's row centre (the span is at
    most one pixel longer); inf for polygons."""
    tri, _, x, y = _triangles(d, stream, prim)
    lo = np.full(prim.size, np.inf)
    hi = np.full(prim.size, -np.inf)
    for k in range(3):
        xa, ya, xb, yb = x[k], y[k], x[(k + 1) % 3], y[(k + 1) % 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (py - ya) / (yb - ya)
        on = (t >= 0) & (t <= 1) & (ya != yb)
        xc = xa + np.where(on, t, 0.0) * (xb - xa)
        lo = np.where(on, np.minimum(lo, xc), lo)
        hi = np.where(on, np.maximum(hi, xc), hi)
    return np.where(tri, np.maximum(hi - lo, 0.0), np.inf)


def persp_scale_rel(d: dict) -> float:
    """The relative error the perspective divider puts on all of a pixel's channels alike: recip's
    reciprocal of q, one for the pixel (0 for the other methods and for affine designs)."""
    if d["interp"] != "perspective" or d["persp_method"] != "recip":
        return 0.0
    return recip_rel({"recip_method": "nr", "recip_frac_bits": d["persp_recip_frac_bits"],
                      "recip_seed_bits": d["persp_recip_seed_bits"], "recip_iterations": d["persp_recip_iterations"]})


def _channel_error(d: dict, stream, codes: np.ndarray, frac: int, dda_frac: int, dda_int: int, q_in: float,
                   prim: np.ndarray, px: np.ndarray, py: np.ndarray, common: bool = False) -> np.ndarray:
    """(M, C) error, in channel units, of interpolated channels `codes` (V, C, boundary fraction
    bits `frac`, rounding error q_in) at the pixels: boundary and interpolation stages, affine or
    through the perspective divider (module docstring). `common`: leave out the divider's scale
    common to the pixel's channels (persp_scale_rel), which a vector's normaliser takes as a
    change of length, not of direction (_unit_error)."""
    if d["interp"] != "perspective":
        t = _interp_terms(d, stream, codes, frac, dda_frac, dda_int)
        return q_in + _interp_at(t, prim, px, py)
    a = stream.arrays
    offs = a["prim_offsets"]
    pf = d["persp_frac_bits"]
    v = codes.astype(np.float64) / 2.0 ** frac
    qh = a["invw_q"].astype(np.float64) / 2.0 ** pf
    from .stream import invw_normalised

    qt = invw_normalised(a["invw"], offs)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel_q = np.where(qt > 0, np.abs(qh - qt) / qt, np.inf)
    dmax = _per_prim(rel_q, offs, np.maximum)
    rng = _per_prim(v, offs, np.maximum) - _per_prim(v, offs, np.minimum) + 2 * q_in
    amax = _per_prim(np.abs(v), offs, np.maximum) + q_in
    qmin = _per_prim(qh, offs, np.minimum)
    # the codes' weights b q' / sum(b q') against b q / sum(b q), q' = q (1 + delta): their sum of
    # differences is at most 2 dmax / (1 - dmax), and 2 whatever dmax (two sets of weights each
    # summing to 1), so the attribute moves by at most that half times its range
    with np.errstate(divide="ignore", invalid="ignore"):
        weights = np.where(dmax < 0.5, dmax / (1 - dmax), 1.0)
    inp = q_in + weights[:, None] * rng
    # subdivide: the exact points lie within a segment of at most N pixels, and within the span
    N = np.minimum(float(d["persp_span"]), _row_width(d, stream, prim, py) + 1.0) if d["persp_method"] == "subdivide" \
        else np.zeros(prim.size)
    premul = v * qh[:, None]
    tA = _interp_terms(d, stream, premul, 0, dda_frac, dda_int)
    tQ = _interp_terms(d, stream, qh[:, None], 0, dda_frac, dda_int)
    eA = q_round(dda_frac, d["grad_round"]) + _interp_at(tA, prim, px, py, N)
    eQ = _interp_at(tQ, prim, px, py, N)[:, 0]
    Qp, gQ = _plane(d, stream, prim, px, py, qh[:, None])
    Qp, gQ = Qp[:, 0], gQ[:, 0]
    Q = np.where(np.isnan(Qp), qmin[prim], np.maximum(Qp, qmin[prim]))
    lsb = 2.0 ** -(dda_frac + 1)
    am = amax[prim]
    with np.errstate(divide="ignore", invalid="ignore"):
        Qlo = Q - eQ
        if d["persp_method"] == "subdivide":
            # the exact points lie up to N pixels away: Q there (linear along the row, at least the
            # vertices' least inside the primitive)
            Qn = np.where(np.isnan(Qp), qmin[prim], np.maximum(qmin[prim], np.minimum(Qp - N * np.abs(gQ),
                                                                                       Qp + N * np.abs(gQ))))
            Qlo = Qn - eQ
        div = np.where((Qlo > 0)[:, None], (eA + am * eQ[:, None]) / Qlo[:, None], np.inf)
    m = d["persp_method"]
    if m == "exact":
        method = np.full_like(div, lsb)
    elif m == "recip":
        method = np.full_like(div, lsb) if common else am * persp_scale_rel(d) + lsb
    else:
        _, gA = _plane(d, stream, prim, px, py, premul)
        with np.errstate(divide="ignore", invalid="ignore"):
            Qs = np.maximum(Qlo, 0.0)[:, None]
            slope = (np.abs(gA) + am * np.abs(gQ)[:, None]) / Qs
            chord = (N * N / 8 * 2 * np.abs(gQ) / Qs[:, 0])[:, None] * slope
        chord = np.where(np.isnan(chord), np.inf, chord)
        method = 2 * lsb + np.minimum(chord, rng[prim])
    return inp[prim] + div + method


def _norm_rel(d: dict, s_lo: np.ndarray, s_hi: np.ndarray) -> np.ndarray:
    """Relative error of the normaliser's factor for a squared length anywhere in [s_lo, s_hi]
    (normalise.h), the truncation of N.N to norm_sq_frac_bits included; inf where the interval
    reaches below what the method resolves."""
    m, fr, k, fs = d["norm_method"], d["norm_frac_bits"], d["norm_lut_bits"], d["norm_sq_frac_bits"]
    lsb = 2.0 ** -fr
    t = 2.0 ** -fs
    if m == "exact":  # a correctly rounded divide, but the zero vector where N.N truncates to 0
        return np.where(s_lo >= t, 0.0, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        if m in ("none", "taylor1", "taylor2"):
            def g(s):
                r = {"none": np.ones_like(s), "taylor1": (3 - s) / 2,
                     "taylor2": 1 - (s - 1) / 2 + 3 * (s - 1) ** 2 / 8}[m]
                return np.abs(r * np.sqrt(s) - 1)
            # |g| is largest at an end of the interval (it grows away from s = 1 on each side);
            # the series take N.N truncated, up to t below the interval
            lo = s_lo - t
            slop = {"none": 0, "taylor1": 2, "taylor2": 4}[m] * lsb
            return np.where(lo > 0, np.maximum(g(np.maximum(lo, 0.0)), g(s_hi)) + slop * np.sqrt(s_hi), np.inf)
        if m == "lut":
            table = 2.0 ** (1 - k) + 0.5 * lsb
        elif m == "lut_lerp":
            table = 3 * 2.0 ** (-2 * k) + 1.5 * lsb
        else:
            e = 2.0 ** -k + 0.5 * lsb
            for _ in range(d["norm_nr_iterations"]):
                e = 1.5 * e * e + lsb
            table = 2 * e + lsb
        # the table's bound holds against 1/sqrt of the truncated N.N, at most t below s
        trunc = np.where(s_lo > t, np.sqrt(s_lo / (s_lo - t)) - 1, np.inf)
        return (1 + table) * (1 + trunc) - 1


def _unit_error(d: dict, length: np.ndarray, dn: np.ndarray, scale: float = 0.0) -> np.ndarray:
    """Error of the normaliser's unit vector against the exact one, for an interpolated vector of
    length `length` with absolute error dn (vector norm), and a relative error `scale` common to
    its components (the perspective divider's reciprocal), which moves its length only."""
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = length - dn
        direction = np.where(lo > 0, dn / lo, np.inf)
        lo_s = np.where(lo > 0, lo * (1 - scale), 0.0)
        rel = _norm_rel(d, lo_s * lo_s, ((length + dn) * (1 + scale)) ** 2)
        rnd = math.sqrt(3) * q_round(d["unit_frac_bits"], d["norm_round"])
        return direction + rel + rnd


def power_error(d: dict, n: int, x_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(method error, slope) of the power unit at inputs up to x_hi (power.h), in value: the
    output is within err + slope |dx| of x^n for an input off by dx."""
    f, k, m = d["power_frac_bits"], d["power_lut_bits"], d["power_method"]
    lsb = 2.0 ** -f
    x_hi = np.clip(x_hi, 0.0, 1.0)
    slope = n * x_hi ** (n - 1)
    if m == "exact":
        err = np.full_like(x_hi, 0.5 * lsb + 2.0 ** -40)
    elif m == "lut":
        h = 2.0 ** -(k + 1)
        err = np.minimum(1.0, n * np.minimum(1.0, x_hi + h) ** (n - 1) * h) + 0.5 * lsb
    elif m == "lut_lerp":
        w = 2.0 ** -k
        chord = n * (n - 1) / 8 * w * w * np.minimum(1.0, x_hi + w) ** max(n - 2, 0) if n > 1 else 0.0 * x_hi
        err = np.minimum(1.0, chord) + 1.5 * lsb
    elif m == "squaring":
        err = np.full_like(x_hi, min(n, 2 ** (f // 2)) * lsb)
    else:  # schlick: its own curve, x / (n - n x + x), against x^n
        s = lambda t: t / (n - n * t + t)
        err = np.abs(s(x_hi) - x_hi ** n) + 0.5 * lsb
        slope = n / (n - (n - 1) * x_hi) ** 2
    return err, slope


@dataclass
class FrameBounds:
    """The bound of every measured pixel and what explains the pixels above it."""

    bound: np.ndarray        # (H, W, 3) LSB; nan where not measured, inf where the design has none
    measured: np.ndarray     # (H, W) both drew the same primitive
    excused: np.ndarray      # (H, W) measured, and its primitive had an explaining event
    gate: np.ndarray         # (H, W) Phong pixels whose specular gate lies within N.L's error
    prim_excused: np.ndarray  # (P,) primitives with an explaining event
    prim_events: np.ndarray  # (P,) event masks (engine's, with input saturation added)


def frame_bounds(d: dict, stream, model_id: np.ndarray, ref_id: np.ndarray, prim_events: np.ndarray,
                 shade_aux: np.ndarray | None) -> FrameBounds:
    """Per-pixel bound of design d on this stream (docstring of this module)."""
    H, W = model_id.shape
    ev, prim_excused = _events(d, stream, prim_events)
    measured = (model_id >= 0) & (model_id == ref_id)
    bound = np.full((H, W, 3), np.nan)
    gate = np.zeros((H, W), bool)
    ys, xs = np.nonzero(measured)
    bound[ys, xs], gate[ys, xs] = pixel_bounds(d, stream, ys, xs, model_id[ys, xs], shade_aux)
    excused = measured & prim_excused[np.maximum(model_id, 0)] if prim_excused.size else np.zeros_like(measured)
    return FrameBounds(bound, measured, excused, gate, prim_excused, ev)


def _events(d: dict, stream, prim_events: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(event masks with input saturation added, which primitives an event explains)."""
    ev = prim_events.astype(np.int64) | np.where(input_events(d, stream), EV_INPUT, 0)
    return ev, (ev & EXPLAINING) != 0


def min_bound(d: dict) -> float:
    """What every pixel's bound is at least: the output's rounding and the rounded reference's."""
    return (1.0 if d["out_round"] == "trunc" else 0.5) + 0.5


def pixel_bounds(d: dict, stream, ys: np.ndarray, xs: np.ndarray, prim: np.ndarray,
                 shade_aux: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """((n, 3) bound in LSB, inf where the design has none; (n,) uncertain specular gate) of the
    pixels (ys, xs), drawn by primitives prim."""
    a = stream.arrays
    S = float(2 ** d["out_bits"] - 1)
    px, py = xs + 0.5, ys + 0.5
    shading = a["prim_shading"][prim]
    col = np.zeros((prim.size, 3))
    gate = np.zeros(prim.size, bool)
    q_col = q_round(d["color_frac_bits"], d["color_round"])
    # flat: the flat colour's code; depth interpolates it with zero gradients, exactly
    col[shading == 0] = q_col
    g = shading == 1
    if g.any():
        col[g] = _channel_error(d, stream, a["color_q"], d["color_frac_bits"], d["dda_frac_bits"], d["dda_int_bits"],
                                q_col, prim[g], px[g], py[g])
    ph = shading == 2
    if ph.any():
        aux = None
        if shade_aux is not None:
            H, W, A = shade_aux.shape
            aux = np.take(shade_aux.reshape(H * W, A), ys[ph] * W + xs[ph], axis=0)
        col[ph], gate[ph] = _phong(d, stream, prim[ph], px[ph], py[ph], aux)
    col = np.where(np.isnan(col), np.inf, col)
    return col * S + min_bound(d), gate


def _phong(d: dict, stream, prim, px, py, aux) -> tuple[np.ndarray, np.ndarray]:
    """(M, 3) colour error in value of Phong pixels, and which have an uncertain gate."""
    a = stream.arrays
    M = prim.size
    K = a["light_dir"].shape[0]
    nf, fu, pf, fo = d["normal_frac_bits"], d["unit_frac_bits"], d["power_frac_bits"], d["shade_frac_bits"]
    q_n = q_round(nf, d["color_round"])
    q_col = q_round(d["color_frac_bits"], d["color_round"])
    q_pf = q_round(pf, d["shade_round"]) if 2 * fu > pf else 0.0
    q_o = q_round(fo, d["shade_round"])
    # the norm of (M, 3) errors, the squares added in order (as np.sum does, at a third of its time)
    vec = lambda e3: np.sqrt(e3[:, 0] * e3[:, 0] + e3[:, 1] * e3[:, 1] + e3[:, 2] * e3[:, 2])  # noqa: E731
    nd = (nf, d["normal_dda_frac_bits"], d["normal_dda_int_bits"], q_n)
    sc = persp_scale_rel(d)
    dN = vec(_channel_error(d, stream, a["normal_q"], *nd, prim, px, py, common=True))
    nlen = aux[:, 0].astype(np.float64)
    eN = _unit_error(d, nlen, dN, sc)
    interp = a["light_interp"].astype(bool)
    q_unit = math.sqrt(3) * q_round(fu, d["color_round"])
    mat = a["prim_material"][prim]
    shin = a["mat_shininess"]
    # the colour error a channel at a time, and each material's pixels with its own scalars (a
    # scene has a material or a few: its coefficients gathered per pixel cost more than the sums)
    err = [np.zeros(M) + q_col + q_o for _ in range(3)]
    gate_any = np.zeros(M, bool)
    V = a["normal_q"].shape[0]
    dif_tab, spe_tab = np.asarray(a["mat_diffuse"]), np.asarray(a["mat_specular"])
    has_spec = bool(np.any(spe_tab != 0))
    mats = np.flatnonzero(np.bincount(mat)) if M else np.zeros(0, np.int64)
    groups = [(int(m), slice(None) if mats.size == 1 else np.nonzero(mat == m)[0]) for m in mats]
    for k in range(K):
        dk = aux[:, 1 + 4 * k].astype(np.float64)
        xk = aux[:, 2 + 4 * k].astype(np.float64)
        if interp[k]:
            lq = np.ascontiguousarray(a["vlight_q"].reshape(V, K, 3)[:, k])
            hq = np.ascontiguousarray(a["vhalf_q"].reshape(V, K, 3)[:, k])
            eL = _unit_error(d, aux[:, 3 + 4 * k].astype(np.float64),
                             vec(_channel_error(d, stream, lq, *nd, prim, px, py, common=True)), sc)
            eH = _unit_error(d, aux[:, 4 + 4 * k].astype(np.float64),
                             vec(_channel_error(d, stream, hq, *nd, prim, px, py, common=True)), sc)
        else:
            eL = eH = np.full(M, q_unit)
        dd_raw = eN + eL + eN * eL
        dd = dd_raw + q_pf
        if d["shade_model"] == "phong":
            dx = 2 * (dd_raw * (1 + eN) + eN) + eL + q_pf
        else:
            dx = eN + eH + eN * eH + q_pf
        x_eff = np.maximum(xk, 0.0)
        x_hi = np.minimum(1.0, x_eff + dx)
        # the gate N.L > 0 compares the exact product of N' and L: uncertain within its error
        # (and the float32 of the reference's N.L)
        uncertain = np.abs(dk) <= dd_raw + 1e-6
        off = (dk < 0) & ~uncertain
        d_pos = np.maximum(dk, 0.0)
        for m, sel in groups:
            n = int(shin[m])
            pe, slope = power_error(d, n, x_hi[sel])
            y_err = pe + slope * dx[sel]
            y_max = np.minimum(1.0, x_hi[sel] ** n + pe)
            y_ref = np.where(dk[sel] > 0, x_eff[sel] ** n, 0.0)
            unc, dd_m = uncertain[sel], dd[sel]
            if spe_tab[m, k].max() > 0:
                gate_any[sel] |= unc
            y_spe = np.where(unc, np.maximum(y_err, y_max), y_err)
            q_dif = q_col * (d_pos[sel] + dd_m)
            q_spe = q_col * (y_ref + y_err)
            for c in range(3):
                # a coefficient the material does not have contributes nothing, whatever the error
                e_dif = (0.0 if dif_tab[m, k, c] == 0 else dif_tab[m, k, c] * dd_m) + q_dif
                e_spe = 0.0 if spe_tab[m, k, c] == 0 else spe_tab[m, k, c] * y_spe
                if has_spec:
                    e_spe = e_spe + q_spe
                err[c][sel] += np.where(off[sel], 0.0, e_dif + e_spe)
    return np.stack(err, axis=1), gate_any


def check(f, fb: FrameBounds) -> dict:
    """The no-silent-error figures of a frame (docs/metrics.md): pixels above their bound that
    no event of their primitive explains, the first of them, and what the bound left out.
    Computed on the measured pixels only (the bound is nan elsewhere), in raster order."""
    ys, xs = np.nonzero(fb.measured)
    bnd = fb.bound[ys, xs]                                   # (n, 3)
    exc = fb.excused[ys, xs]
    gate = fb.gate[ys, xs]
    silent, over = _silent(f, ys, xs, bnd, exc)
    fin = np.isfinite(bnd)
    inside = ~exc
    b_in = np.where(inside[:, None] & fin, bnd, -np.inf)
    b_max = b_in.max(initial=-np.inf)
    out_gate = inside & ~gate
    b_og = np.where(out_gate[:, None], b_in, -np.inf).max(initial=-np.inf)
    unbounded = ~fin.all(axis=1)
    names = {}
    for p in np.nonzero(fb.prim_excused)[0]:
        for n in event_names(int(fb.prim_events[p] & EXPLAINING)):
            names[n] = names.get(n, 0) + 1
    return {
        **silent,
        "bound": {
            "max_lsb": round(float(b_max), 3) if np.isfinite(b_max) else None,
            "max_lsb_outside_gate": round(float(b_og), 3) if out_gate.any() else None,
            "pixels_checked": int(inside.sum()),
            "pixels_unbounded": int((unbounded & inside).sum()),
            "gate_pixels": int((gate & inside).sum()),
            "excused_pixels": int(exc.sum()),
            "excused_primitives": int(fb.prim_excused.sum()),
            "excused_by": names,
            "above_bound_excused_pixels": int((over & exc).sum()),
            "finite_channels": int(fin.sum()),
        },
    }


def _silent(f, ys: np.ndarray, xs: np.ndarray, bnd: np.ndarray, exc: np.ndarray) -> tuple[dict, np.ndarray]:
    """The silent-error figures of the pixels (ys, xs) in raster order, with bounds bnd (n, 3)
    and excused exc (n,); and which of them are above their bound."""
    from . import metrics

    bits = f.design["out_bits"]
    H, W = f.model_id.shape
    flat = ys * W + xs
    _, code = metrics.reference_codes(np.take(f.ref_rgb.reshape(H * W, 3), flat, axis=0), bits)
    model = np.take(f.model_rgb.reshape(H * W, 3), flat, axis=0)
    err = np.abs(model.astype(np.float64) - code)
    over = err > bnd + 1e-9
    silent = over & ~exc[:, None]
    any3 = lambda b: b[:, 0] | b[:, 1] | b[:, 2]  # noqa: E731  (.any(axis=1) takes ten times as long)
    pix = any3(silent)
    listed = []
    for k in np.nonzero(pix)[0][:SILENT_LISTED]:
        ch = int(np.argmax(np.where(silent[k], err[k] - bnd[k], -np.inf)))
        y, x = int(ys[k]), int(xs[k])
        listed.append({"x": x, "y": y, "primitive": int(f.model_id[y, x]), "channel": "rgb"[ch],
                       "model_code": int(model[k, ch]), "reference": float(f.ref_rgb[y, x, ch]),
                       "error_lsb": int(err[k, ch]), "bound_lsb": round(float(bnd[k, ch]), 3)})
    return {"silent_error_pixels": int(pix.sum()), "silent_errors": listed}, any3(over)


def silent_errors(f, candidates: np.ndarray) -> dict:
    """The silent-error figures of check(), with the bound evaluated only at `candidates`: the
    flat indices, in raster order, of every measured pixel whose error exceeds min_bound(design)
    (metrics.frame_errors gives them). No other pixel can be above its bound, so the figures
    are check()'s, at a fraction of the cost where errors are small (what a sweep row needs)."""
    d = f.design
    W = f.model_id.shape[1]
    ys, xs = np.divmod(np.asarray(candidates, np.int64), W)
    prim = f.model_id[ys, xs]
    _, prim_excused = _events(d, f.stream, f.prim_events)
    bnd, _ = pixel_bounds(d, f.stream, ys, xs, prim, f.shade_aux)
    exc = prim_excused[prim] if prim_excused.size else np.zeros(prim.size, bool)
    return _silent(f, ys, xs, bnd, exc)[0]
