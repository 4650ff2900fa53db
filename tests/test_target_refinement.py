"""Backing the estimated target out of the keypoints' fingers (grasp.target_refinement)."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from handover_drake.envs.handover_env import HandoverEnv
from handover_drake.grasp.pose_estimation import estimate_object_pose
from handover_drake.grasp.target_refinement import (
    FINGER_RADIUS,
    HOLD_OFFSETS_T,
    STEP,
    clear_of_fingers,
    keypoint_clearance,
    object_sdf,
    refined_object_pose,
)
from handover_drake.hand.keypoints import KEYPOINT_INDEX


def test_object_shapes_come_from_their_sdf():
    ball = object_sdf("ball")  # sphere, radius 35 mm
    np.testing.assert_allclose(ball(np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]])), [-0.035, 0.015])
    bar = object_sdf("handle_bar")  # cylinder along z, radius 15 mm, length 160 mm
    np.testing.assert_allclose(bar(np.array([[0.02, 0.0, 0.0], [0.0, 0.0, 0.09], [0.0, 0.0, 0.0]])),
                               [0.005, 0.01, -0.015])
    card = object_sdf("card")  # box 45 x 4 x 70 mm
    np.testing.assert_allclose(card(np.array([[0.0, 0.01, 0.0], [0.0, 0.0, 0.0]])), [0.008, -0.002])


def _hand_far_away():
    """Keypoints of a hand 1 m from the origin: no bone near an object there."""
    rng = np.random.default_rng(0)
    return np.array([1.0, 0.0, 0.0]) + 0.05 * rng.random((21, 3))


def test_a_target_with_room_is_left_as_it_is():
    keypoints = _hand_far_away()
    X_WT = RigidTransform([0.0, 0.0, 0.0])
    assert keypoint_clearance(X_WT, keypoints, "ball") > 0.5
    assert clear_of_fingers(X_WT, keypoints, "wc").IsExactlyEqualTo(X_WT)


def test_a_target_in_the_fingers_slides_back_along_the_approach_until_clear():
    keypoints = _hand_far_away()
    # The index finger's middle bone runs along y, 25 mm behind the ball's centre.
    keypoints[KEYPOINT_INDEX["index_pip"]] = [-0.025, -0.03, 0.0]
    keypoints[KEYPOINT_INDEX["index_dip"]] = [-0.025, 0.03, 0.0]
    X_WT = RigidTransform()
    assert keypoint_clearance(X_WT, keypoints, "ball") == pytest.approx(0.025 - 0.035 - FINGER_RADIUS, abs=0.002)
    X_refined = clear_of_fingers(X_WT, keypoints, "wc")  # the ball comes in along +x of T
    shift = X_refined.translation()
    np.testing.assert_allclose(shift[1:], 0.0, atol=1e-12)
    assert shift[0] == pytest.approx(0.035 + FINGER_RADIUS - 0.025, abs=0.002)
    assert keypoint_clearance(X_refined, keypoints, "ball") >= 0.0
    assert keypoint_clearance(RigidTransform(shift - [STEP, 0.0, 0.0]), keypoints, "ball") < 0.0


def test_the_envs_target_is_eq1_backed_out_of_the_fingers():
    assert "wh" not in HOLD_OFFSETS_T
    env = HandoverEnv(fidelity="kinematic", topologies=("wh",))
    moved = 0
    for seed in range(30):
        env.reset(seed=seed)
        backend = env.backend
        keypoints = backend.station.GetOutputPort("schunk.keypoints").Eval(backend.station_context).reshape(21, 3)
        X_WT_eq1 = estimate_object_pose(keypoints, "wh")
        if keypoint_clearance(X_WT_eq1, keypoints, "large_cylinder") < 0.0:
            moved += 1
            assert not backend.X_WT.IsNearlyEqualTo(X_WT_eq1, 1e-9)
            assert backend.object_clearance(backend.X_WT) > backend.object_clearance(X_WT_eq1)
        else:
            assert backend.X_WT.IsExactlyEqualTo(X_WT_eq1)
    assert moved > 0  # wh: 23 % of the evaluation's receivers (benchmarks/target_clearance.py)


def test_the_rc_target_moves_by_its_hold_offset_before_the_clearance():
    keypoints = _hand_far_away()
    X_WT_eq1 = estimate_object_pose(keypoints, "rc")
    expected = clear_of_fingers(X_WT_eq1 @ RigidTransform(HOLD_OFFSETS_T["rc"]), keypoints, "rc")
    assert refined_object_pose(keypoints, "rc").IsExactlyEqualTo(expected)
    assert "wc" not in HOLD_OFFSETS_T
    assert refined_object_pose(keypoints, "wc").IsExactlyEqualTo(
        clear_of_fingers(estimate_object_pose(keypoints, "wc"), keypoints, "wc"))
