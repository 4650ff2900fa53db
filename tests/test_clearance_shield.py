"""The clearance shield: the nearest commanded motion that keeps the hand's clearance condition."""

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

from handover_drake.control.clearance_shield import (
    ClearanceShield,
    ClosePair,
    hand_motion_over_step,
    shielded_pose,
)
from handover_drake.rl.envs.handover_env import HandoverEnv
from handover_drake.rl.envs.registration import MAX_EPISODE_STEPS

SHIELD = ClearanceShield(margin=0.001, rate=0.5)
X_WO = RigidTransform(np.array([0.5, 0.0, 1.0]))


def _wall(distance: float, at=(0.0, 0.0, 0.0), normal=(-1.0, 0.0, 0.0)) -> ClosePair:
    """A receiver geometry ``distance`` beyond the robot's witness point ``at`` (relative to
    the object's origin), ``normal`` pointing away from it."""
    return ClosePair(distance, X_WO.translation() + np.asarray(at), np.asarray(normal))


def test_a_command_that_keeps_the_condition_passes_unchanged():
    X_WD = RigidTransform(X_WO.translation() + [-0.005, 0.004, 0.0])  # away from the wall, along it
    assert shielded_pose(X_WO, X_WD, [], SHIELD) is X_WD
    assert shielded_pose(X_WO, X_WD, [_wall(0.004)], SHIELD) is X_WD
    toward = RigidTransform(X_WO.translation() + [0.0014, 0.0, 0.0])  # less than half of 4 - 1 mm
    assert shielded_pose(X_WO, toward, [_wall(0.004)], SHIELD) is toward


def test_a_command_into_the_hand_keeps_its_share_of_the_clearance_and_its_sideways_part():
    X_WD = RigidTransform(X_WO.translation() + [0.010, 0.004, -0.002])
    X_WS = shielded_pose(X_WO, X_WD, [_wall(0.004)], SHIELD)
    step = X_WS.translation() - X_WO.translation()
    np.testing.assert_allclose(step, [0.0015, 0.004, -0.002], atol=1e-5)  # 0.5 * (4 - 1) mm along the normal
    # within the margin the pair may not come nearer; along the wall it still moves
    X_WS = shielded_pose(X_WO, X_WD, [_wall(0.0005)], SHIELD)
    np.testing.assert_allclose(X_WS.translation() - X_WO.translation(), [0.0, 0.004, -0.002], atol=1e-5)


def test_the_object_gives_way_to_a_hand_coming_at_it():
    still = RigidTransform(X_WO.translation())
    assert shielded_pose(X_WO, still, [_wall(0.004)], SHIELD, np.zeros(3)) is still
    # the hand comes 3 mm nearer along the pair's normal: the object may close at most 1.5 - 3 mm
    X_WS = shielded_pose(X_WO, still, [_wall(0.004)], SHIELD, np.array([-0.003, 0.0, 0.0]))
    np.testing.assert_allclose(X_WS.translation() - X_WO.translation(), [-0.0015, 0.0, 0.0], atol=1e-5)
    # moving away it leaves the command as it was
    toward = RigidTransform(X_WO.translation() + [0.003, 0.0, 0.0])
    assert shielded_pose(X_WO, toward, [_wall(0.004)], SHIELD, np.array([0.002, 0.0, 0.0])) is toward
    assert SHIELD.query_horizon(np.array([0.0, 0.003, 0.004])) == pytest.approx(SHIELD.horizon + 0.005)
    np.testing.assert_allclose(hand_motion_over_step(np.array([0.0, 0.0, 0.03]), 0.1, 0.5), [0.0, 0.0, 0.006])


def test_a_rotation_that_swings_a_point_into_the_hand_is_limited_too():
    # The witness point 5 cm along y of the object's origin, the wall 4 mm along +x of it: a
    # turn theta about z moves the point by -0.05 theta along x. The command, a pure turn of
    # -0.1 rad, would move it 5 mm. The nearest admissible motion (rotation weighed by
    # rotation_length = 5 cm): dx = -mu, theta = -0.1 + 20 mu with -dx + 0.05 theta = -1.5 mm,
    # i.e. mu = 1.75 mm: the object backs off 1.75 mm and turns -0.065 rad.
    pair = _wall(0.004, at=(0.0, 0.05, 0.0))
    X_WD = RigidTransform(RotationMatrix(AngleAxis(-0.1, [0, 0, 1])), X_WO.translation())
    X_WS = shielded_pose(X_WO, X_WD, [pair], SHIELD)
    swing = X_WO.rotation().InvertAndCompose(X_WS.rotation()).ToAngleAxis()
    np.testing.assert_allclose(swing.angle() * swing.axis(), [0.0, 0.0, -0.065], atol=1e-4)
    np.testing.assert_allclose(X_WS.translation() - X_WO.translation(), [-0.00175, 0.0, 0.0], atol=1e-5)


def test_pinched_within_the_margin_the_object_holds_between_the_fingers_and_slides_along_them():
    X_WD = RigidTransform(X_WO.translation() + [0.01, 0.003, 0.0])
    pinch = [_wall(0.0002), _wall(0.0002, normal=(1.0, 0.0, 0.0))]  # within the margin on both sides
    X_WS = shielded_pose(X_WO, X_WD, pinch, SHIELD)
    np.testing.assert_allclose(X_WS.translation() - X_WO.translation(), [0.0, 0.003, 0.0], atol=1e-6)


def test_bad_shield_parameters_are_a_clear_error():
    for bad in ({"margin": -0.001}, {"margin": 0.03}, {"rate": 0.0}, {"rate": 1.5}, {"rotation_length": 0.0}):
        with pytest.raises(ValueError, match="clearance shield"):
            ClearanceShield(**bad)


def _servo_episode(env: HandoverEnv, seed: int) -> dict:
    observation, _ = env.reset(seed=seed)
    for _ in range(MAX_EPISODE_STEPS):
        action = np.clip(-np.r_[observation[:3] / 0.01, observation[3:6] / 0.05], -1, 1)
        observation, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info


@pytest.mark.slow
def test_behind_the_shield_the_straight_line_servo_reaches_wh_targets_it_touches_without():
    # wh seeds 0 and 6: the straight line to the target runs into the receiver's fingers.
    plain = HandoverEnv(topologies=("wh",), terminate_on_success=True, terminate_on_contact=True)
    shielded = HandoverEnv(topologies=("wh",), terminate_on_success=True, terminate_on_contact=True,
                           shield_margin=0.001)
    for seed in (0, 6):
        assert _servo_episode(plain, seed)["status"] == "FAILURE_HUMAN_CONTACT"
        info = _servo_episode(shielded, seed)
        assert info["status"] == "SUCCESS" and info["contacts_so_far"] == 0


@pytest.mark.slow
def test_the_dynamic_shield_is_off_while_the_receivers_hand_closes_and_on_again_at_reset():
    env = HandoverEnv(fidelity="dynamic", topologies=("wh",), shield_margin=0.001)
    env.reset(seed=0)
    twist = env.backend._twist
    twist_context = lambda: twist.GetMyContextFromRoot(env.backend.simulator.get_context())  # noqa: E731
    assert twist.HasInputPort("query_object") and twist_context().get_numeric_parameter(0)[0] == 1.0
    env.close_and_hold()
    assert twist_context().get_numeric_parameter(0)[0] == 0.0
    env.reset(seed=1)
    assert twist_context().get_numeric_parameter(0)[0] == 1.0
