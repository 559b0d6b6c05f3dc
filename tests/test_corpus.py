"""The no-silent-error invariant over a randomized corpus (pyharness/corpus.py): random valid
designs on random scenes (shapes and a mesh, flat, Gouraud and Phong, kept polygons, point and
directional lights, orthographic and perspective cameras) and random screen-space streams
(triangles and convex polygons from slivers to past the frame). Every case: no pixel above the
design's bound without an event of its primitive, and the model covers exactly what the
reference covers. This is the fast slice; `make soak` runs the long one."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pyharness import corpus
from pyharness.corpus import HypothesisDraw, RngDraw


@settings(max_examples=250, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.data())
def test_no_silent_error_and_exact_coverage(data):
    o = corpus.run_case(HypothesisDraw(data))
    if o is None:
        return
    assert o.silent == 0, f"{o.kind}: {o.silent} silent pixels, first {o.first_silent[:3]}, design {o.design}"
    assert o.coverage_mismatch == 0, f"{o.kind}: coverage differs at {o.coverage_mismatch} pixels"


def test_seeded_cases_are_reproducible_and_check_pixels():
    a = [corpus.run_case(RngDraw(s)) for s in range(40)]
    b = [corpus.run_case(RngDraw(s)) for s in range(40)]
    done = [x for x in a if x is not None]
    assert len(done) >= 30
    assert [(x.kind, x.max_abs_lsb, x.checked_pixels) for x in done] == [
        (x.kind, x.max_abs_lsb, x.checked_pixels) for x in b if x is not None]
    assert sum(x.checked_pixels for x in done) > 10000
    assert {x.kind for x in done} == {"scene", "stream"}
    assert all(x.silent == 0 and x.coverage_mismatch == 0 for x in done)


def test_the_corpus_sees_a_broken_model(monkeypatch):
    """The check is not vacuous: the same corpus with the model's image off by 3 LSB on one
    channel of every pixel fails."""
    from pyharness import render

    real = render.run_both

    def broken(*args, **kw):
        r = real(*args, **kw)
        drawn = r.ids >= 0
        r.rgb[drawn, 0] = np.minimum(r.rgb[drawn, 0].astype(np.int64) + 3, 2 ** 16 - 1).astype(np.uint16)
        return r

    monkeypatch.setattr(corpus, "run_both", broken)
    outs = [corpus.run_case(RngDraw(s)) for s in range(20)]
    assert sum(1 for o in outs if o is not None and o.silent) >= 10
