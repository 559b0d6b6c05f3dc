"""The error figures of metrics.py on a frame small enough to count by hand (docs/metrics.md)."""

import math

import numpy as np
import pytest

from pyharness import metrics

# 2 x 3 pixels at 8 bits. The model draws (0,0) (0,1) (1,0) (1,1) (1,2); the reference (0,0)
# (0,2) (1,0) (1,1) (1,2): (0,1) is the model's alone and (0,2) the reference's alone, and at
# (1,2) both drew, different primitives.
MODEL_ID = np.array([[0, 0, -1], [1, 1, 0]], np.int32)
REF_ID = np.array([[0, -1, 3], [1, 1, 2]], np.int32)
MODEL = np.zeros((2, 3, 3), np.uint16)
REF = np.zeros((2, 3, 3))
MODEL[0, 0], REF[0, 0] = (10, 21, 28), np.array([10, 20, 30]) / 255      # errors 0, +1, -2
MODEL[1, 0], REF[1, 0] = (100, 100, 100), np.array([100, 100, 100]) / 255  # exact
MODEL[1, 1], REF[1, 1] = (255, 250, 0), (1.3, 1.0, 0.0)                  # 1.3 clamps to 255: 0, -5, 0
MODEL[1, 2], REF[1, 2] = (127, 128, 129), (0.5, 0.5, 0.5)                # 127.5 rounds to even 128: -1, 0, +1
MODEL[0, 1], REF[0, 2] = (7, 7, 7), (0.9, 0.9, 0.9)                      # drawn by one side only


def test_figures_without_a_depth_unit():
    m = metrics.shading_error(MODEL, MODEL_ID, REF, REF_ID, 8)
    assert m["pixels_covered"] == 4
    assert m["coverage_mismatch_pixels"] == 2
    assert m["primitive_mismatch_pixels"] == 1 and m["visibility_max_abs_lsb"] == 1
    assert m["channels_measured"] == 12
    abs_err = [0, 1, 2, 0, 0, 0, 0, 5, 0, 1, 0, 1]
    assert m["max_abs_lsb"] == 5
    assert m["error_histogram"] == [7, 3, 1, 0, 0, 1]
    assert m["exact_fraction"] == pytest.approx(7 / 12)
    assert m["within_1lsb_fraction"] == pytest.approx(10 / 12)
    assert m["mean_abs_lsb"] == pytest.approx(sum(abs_err) / 12)
    assert m["mean_signed_lsb"] == pytest.approx(-6 / 12)
    assert m["rms_lsb"] == pytest.approx(math.sqrt(32 / 12))
    # against the unrounded reference: 127.5 is off by 0.5 either way, 1.5 at 129
    sq = [0, 1, 4, 0, 0, 0, 0, 25, 0, 0.25, 0.25, 2.25]
    assert m["rms_lsb_vs_exact"] == pytest.approx(math.sqrt(sum(sq) / 12))
    assert m["max_abs_lsb_vs_exact"] == pytest.approx(5)
    assert m["psnr_db"] == pytest.approx(10 * math.log10(255 ** 2 / (sum(sq) / 12)))


def test_a_depth_unit_keeps_visibility_apart():
    m = metrics.shading_error(MODEL, MODEL_ID, REF, REF_ID, 8, depth_unit=True)
    assert m["channels_measured"] == 9 and m["primitive_mismatch_pixels"] == 1
    assert m["error_histogram"] == [6, 1, 1, 0, 0, 1]
    assert m["exact_fraction"] == pytest.approx(6 / 9)


def test_error_map():
    e = metrics.error_lsb_map(MODEL, MODEL_ID, REF, REF_ID, 8)
    assert e.tolist() == [[2, -1, -1], [0, 5, 1]]
    empty = metrics.error_lsb_map(MODEL, np.full((2, 3), -1), REF, np.full((2, 3), -1), 8)
    assert (empty == -2).all()


def test_reference_codes_round_half_to_even_after_clamping():
    exact, code = metrics.reference_codes(np.array([-0.2, 0.5, 1.7, 0.501960784313725]), 8)
    assert exact.tolist()[:3] == [0.0, 127.5, 255.0] and code.tolist() == [0.0, 128.0, 255.0, 128.0]
    exact, code = metrics.reference_codes(np.array([0.5]), 10)
    assert code.tolist() == [512.0]  # 511.5 to even


def test_flip_is_zero_for_identical_frames_and_grows_with_the_difference():
    from pyharness import metrics

    rng = np.random.default_rng(3)
    ref = rng.random((48, 64, 3))
    codes = np.rint(ref * 255).astype(np.uint16)
    exact = metrics.flip_figures(codes, codes / 255.0, 8)
    assert exact["flip_mean"] == 0.0 and exact["flip_max"] == 0.0
    small = metrics.flip_figures(np.clip(codes.astype(int) + 2, 0, 255), codes / 255.0, 8)
    large = metrics.flip_figures(np.clip(codes.astype(int) + 40, 0, 255), codes / 255.0, 8)
    assert 0 < small["flip_mean"] < large["flip_mean"] <= 1


def test_the_pixels_a_bound_must_look_at():
    # over 1 LSB: (0,0) at 2 and (1,1) at 5; (1,2) is another primitive's, (1,0) exact
    _, over = metrics.frame_errors(MODEL, MODEL_ID, REF, REF_ID, 8, over_lsb=1.0)
    assert over.tolist() == [0, 4]
    _, over = metrics.frame_errors(MODEL, MODEL_ID, REF, REF_ID, 8, over_lsb=4.5)
    assert over.tolist() == [4]
    _, over = metrics.frame_errors(MODEL, MODEL_ID, REF, REF_ID, 8)
    assert over.size == 0


def test_a_reference_that_is_not_a_number_is_refused():
    from pyharness import native

    ref = REF.copy()
    ref[1, 0, 2] = np.nan
    with pytest.raises(native.SpanfxError, match="pixel 3 channel 2"):
        metrics.shading_error(MODEL, MODEL_ID, ref, REF_ID, 8)
    ref[1, 0, 2] = 0.0
    ref[0, 2, 0] = np.nan  # the reference's alone: not measured
    metrics.shading_error(MODEL, MODEL_ID, ref, REF_ID, 8)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("depth_unit", [False, True])
def test_figures_of_random_frames_against_whole_frame_arrays(seed, depth_unit):
    rng = np.random.default_rng(seed)
    H, W, bits = 17, 23, [8, 10, 12, 5][seed]
    S = 2 ** bits - 1
    mid = rng.integers(-1, 3, (H, W)).astype(np.int32)
    rid = np.where(rng.random((H, W)) < 0.8, mid, rng.integers(-1, 3, (H, W))).astype(np.int32)
    ref = rng.random((H, W, 3)) * 1.2 - 0.1
    model = np.clip(np.rint(np.clip(ref, 0, 1) * S) + rng.integers(-3, 4, (H, W, 3)), 0, S).astype(np.uint16)
    m = metrics.shading_error(model, mid, ref, rid, bits, depth_unit)
    drawn = (mid >= 0) & (rid >= 0)
    keep = drawn & ~((mid != rid) & depth_unit)
    exact = np.clip(ref, 0, 1) * S
    e = (model.astype(float) - np.rint(exact))[keep].ravel()
    ex = (model.astype(float) - exact)[keep].ravel()
    assert m["pixels_covered"] == drawn.sum() and m["channels_measured"] == e.size
    assert m["coverage_mismatch_pixels"] == ((mid >= 0) != (rid >= 0)).sum()
    assert m["error_histogram"] == np.bincount(np.abs(e).astype(int)).tolist()
    assert m["rms_lsb"] == pytest.approx(np.sqrt(np.mean(e ** 2)), rel=1e-12)
    assert m["mean_signed_lsb"] == pytest.approx(e.mean(), abs=1e-12)
    assert m["rms_lsb_vs_exact"] == pytest.approx(np.sqrt(np.mean(ex ** 2)), rel=1e-12)
    assert m["max_abs_lsb_vs_exact"] == pytest.approx(np.abs(ex).max(), rel=1e-12)
