"""Retargeting hand keypoints to the Schunk SVH: its own keypoints come back, bad input is refused."""

from __future__ import annotations

import numpy as np
import pytest

from handover_drake.grasp.training.synthesis import (
    random_rotations,
    sample_persons,
    synthesize_grasps,
)
from handover_drake.hand.retarget import retarget_to_schunk
from handover_drake.hand.schunk import SCHUNK_LOWER, SCHUNK_UPPER, SchunkKinematics


@pytest.fixture(scope="module")
def kinematics() -> SchunkKinematics:
    return SchunkKinematics()


def _random_postures(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(SCHUNK_LOWER, SCHUNK_UPPER, (n, len(SCHUNK_LOWER)))


@pytest.mark.parametrize("q_true", list(_random_postures(3, seed=0)))
def test_own_keypoints_come_back(kinematics, q_true):
    keypoints = kinematics.keypoints(q_true)
    result = retarget_to_schunk(keypoints)
    assert result.q.shape == (9,)
    assert np.all(result.q >= SCHUNK_LOWER) and np.all(result.q <= SCHUNK_UPPER)
    assert result.residual_per_keypoint_m.shape == (21,) and result.fingertip_residual_m.shape == (5,)
    assert result.residual_per_keypoint_m.max() < 0.003
    assert np.abs(result.q - q_true).max() < 0.05
    assert result.scale == pytest.approx(1.0)
    np.testing.assert_allclose(result.keypoints, kinematics.keypoints(result.q))


def test_scaled_rotated_copy_comes_back(kinematics):
    rng = np.random.default_rng(1)
    for q_true, R in zip(_random_postures(2, seed=2), random_rotations(2, rng)):
        keypoints = 1.4 * kinematics.keypoints(q_true) @ R.T + np.array([0.3, -0.2, 0.9])
        result = retarget_to_schunk(keypoints)
        assert result.scale == pytest.approx(1 / 1.4)
        assert result.residual_per_keypoint_m.max() < 0.003
        assert np.abs(result.q - q_true).max() < 0.05
        # The target is the input moved onto the SVH's palm: its shape is the input's, scaled.
        distances = np.linalg.norm(result.target[:, None] - result.target[None], axis=-1)
        np.testing.assert_allclose(1.4 * distances, np.linalg.norm(keypoints[:, None] - keypoints[None], axis=-1),
                                   atol=1e-9)


def test_a_human_hand_gets_a_posture_within_the_limits():
    rng = np.random.default_rng(3)
    hand = synthesize_grasps(np.array([0]), np.array([0]), sample_persons(1, rng), rng).keypoints[0]
    result = retarget_to_schunk(hand)
    assert np.all(result.q >= SCHUNK_LOWER) and np.all(result.q <= SCHUNK_UPPER)
    assert np.all(np.isfinite(result.residual_per_keypoint_m))
    assert np.median(result.fingertip_residual_m) < 0.03


@pytest.mark.parametrize("bad, message", [
    (np.zeros((20, 3)), "shape"),
    (np.zeros(63), "shape"),
    (np.full((21, 3), np.nan), "NaN"),
    (np.zeros((21, 3)), "degenerate"),
])
def test_bad_input_is_a_value_error(kinematics, bad, message):
    with pytest.raises(ValueError, match=message):
        retarget_to_schunk(bad)


def test_one_nan_or_a_flat_palm_is_refused(kinematics):
    keypoints = kinematics.keypoints(np.zeros(9))
    with_nan = keypoints.copy()
    with_nan[7, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        retarget_to_schunk(with_nan)
    on_a_line = keypoints.copy()
    on_a_line[[0, 5, 9, 13, 17], 1:] = 0.0
    on_a_line[[0, 5, 9, 13, 17], 0] = [0.0, 0.01, 0.02, 0.03, 0.04]
    with pytest.raises(ValueError, match="degenerate"):
        retarget_to_schunk(on_a_line)
