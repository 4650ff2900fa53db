"""The receiver hand is a plug-in: one module per hand under hand/receivers, found by name."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.plant import DiscreteContactApproximation, MultibodyPlant

from handover_drake.hand.receivers import DEFAULT_RECEIVER, RECEIVERS, GraspHabit, get_receiver
from handover_drake.hand.topologies import TOPOLOGIES
from handover_drake.station.scenario import LoadScenario

PACKAGE = Path(__file__).resolve().parents[1] / "handover_drake"
RECEIVERS_DIR = PACKAGE / "hand" / "receivers"
A_PARTICULAR_HAND = re.compile(r"schunk|svh", re.IGNORECASE)


def test_no_module_outside_the_receivers_names_a_particular_hand():
    naming = [f"{path.relative_to(PACKAGE.parent)}:{number}: {line.strip()}"
              for path in sorted(PACKAGE.rglob("*.py")) if RECEIVERS_DIR not in path.parents
              for number, line in enumerate(path.read_text().splitlines(), start=1) if A_PARTICULAR_HAND.search(line)]
    assert not naming, "modules outside hand/receivers that name a hand:\n" + "\n".join(naming)


def test_the_check_finds_a_hand_named_in_any_case():
    assert A_PARTICULAR_HAND.search("the Schunk hand") and A_PARTICULAR_HAND.search("SVH_JOINTS")
    assert not A_PARTICULAR_HAND.search("the receiver's hand")


@pytest.mark.parametrize("name", RECEIVERS)
def test_every_receiver_is_complete(name):
    receiver = get_receiver(name)
    assert receiver.name == name
    assert set(receiver.waiting_postures) == set(receiver.closed_postures) == set(TOPOLOGIES)
    for code in TOPOLOGIES:
        for posture in receiver.template_postures(code):
            assert posture.shape == (receiver.num_actuated,)
            assert np.all(posture >= receiver.lower) and np.all(posture <= receiver.upper)
    assert set(receiver.coupled_joints).isdisjoint(receiver.actuated_joints)
    assert {leader for leader, _ in receiver.coupled_joints.values()} <= set(receiver.actuated_joints)
    assert {receiver.opposition_joint, receiver.spread_joint} <= set(receiver.actuated_joints)
    assert receiver.kinematics().keypoints(receiver.waiting_postures["wc"]).shape == (21, 3)


@pytest.mark.parametrize("name", RECEIVERS)
def test_set_posture_with_places_sets_the_joints_as_joint_by_joint(name):
    receiver = get_receiver(name)
    plant = MultibodyPlant(time_step=0.001)
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kLagged)
    instance = receiver.add_to(plant)
    plant.Finalize()
    by_joint, at_once = plant.CreateDefaultContext(), plant.CreateDefaultContext()
    places = receiver.position_places(plant, instance)
    for code in TOPOLOGIES:
        for posture in receiver.template_postures(code):
            receiver.set_posture(plant, by_joint, instance, posture)
            receiver.set_posture(plant, at_once, instance, posture, places)
            np.testing.assert_array_equal(plant.GetPositions(at_once), plant.GetPositions(by_joint))
            assert np.any(plant.GetPositions(at_once) != 0.0)


def test_a_habit_moves_the_flexions_the_opposition_and_the_spread_apart():
    receiver = get_receiver(DEFAULT_RECEIVER)
    offsets = receiver.habit_offsets(GraspHabit(flexion_bias=0.1, spread=0.2, thumb_opposition=0.3))
    assert offsets[receiver.actuated_joints.index(receiver.spread_joint)] == 0.2
    assert offsets[receiver.actuated_joints.index(receiver.opposition_joint)] == 0.3
    assert np.count_nonzero(offsets == 0.1) == receiver.num_actuated - 2


def test_an_unknown_receiver_is_an_error_naming_the_known_ones():
    with pytest.raises(ValueError, match="unknown receiver 'paw'.*schunk_svh"):
        get_receiver("paw")
    with pytest.raises(ValueError, match="unknown receiver 'paw'"):
        LoadScenario(scenario_text="{receiver: paw}")


def test_the_scenario_names_the_receiver_and_checks_its_posture_size():
    scenario = LoadScenario()
    assert scenario.receiver == DEFAULT_RECEIVER
    joints = get_receiver(scenario.receiver).num_actuated
    with pytest.raises(ValueError, match=f"receiver_posture needs {joints} joint values"):
        LoadScenario(scenario_text="{receiver_posture: [0.0, 0.1]}")
    assert LoadScenario(scenario_text="{receiver_kp: 3.0}").receiver_kp == 3.0


@pytest.mark.parametrize("name", RECEIVERS)
def test_the_target_is_refined_with_the_receivers_own_palm_and_fits(name):
    from handover_drake.grasp.target_refinement import refined_object_pose
    from handover_drake.station.builder import MakeHandoverStation
    from handover_drake.station.receiver_target import receiver_target

    for topology in ("rc", "wt"):
        station = MakeHandoverStation(LoadScenario().replace(receiver=name, topology=topology))
        context = station.CreateDefaultContext()
        keypoints = station.receiver_keypoints(context)
        expected = refined_object_pose(keypoints, topology, receiver=get_receiver(name))
        assert receiver_target(station, context, topology, "keypoints").IsExactlyEqualTo(expected)
        estimator = station.GetSubsystemByName("object_pose_estimator")
        estimator_context = estimator.CreateDefaultContext()
        estimator.GetInputPort("keypoints").FixValue(estimator_context, keypoints.reshape(-1))
        estimator.GetInputPort("topology").FixValue(estimator_context, [TOPOLOGIES.index(topology)])
        assert estimator.GetOutputPort("X_WT").Eval(estimator_context).IsExactlyEqualTo(expected)


def test_the_hand_model_is_the_palms():
    import dataclasses

    from handover_drake.grasp.target_refinement import DEFAULT_PALM, hand_model, palm_edge_points

    receiver = get_receiver(DEFAULT_RECEIVER)
    keypoints = receiver.kinematics().keypoints(receiver.waiting_postures["wc"])
    points, radii = hand_model(keypoints, DEFAULT_PALM)
    other = dataclasses.replace(DEFAULT_PALM, finger_radius=0.005, edge_radius=0.002, edge_depth=0.02)
    other_points, other_radii = hand_model(keypoints, other)
    assert set(np.unique(radii)) == {DEFAULT_PALM.finger_radius, DEFAULT_PALM.edge_radius}
    assert set(np.unique(other_radii)) == {0.005, 0.002} and not np.allclose(points, other_points)
    shift = palm_edge_points(keypoints, other) - palm_edge_points(keypoints, DEFAULT_PALM)
    expected = DEFAULT_PALM.edge_depth - DEFAULT_PALM.edge_radius - (0.02 - 0.002)  # along the palm normal
    np.testing.assert_allclose(np.linalg.norm(shift, axis=1), expected, atol=1e-12)
    without_palm = hand_model(keypoints, dataclasses.replace(DEFAULT_PALM, depth=0.0))[0]
    assert len(without_palm) < len(points)
