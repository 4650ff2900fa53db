"""The human right hand as a receiver: its kinematics against hand.human_hand (the thumb too),
its postures as the classifier reads them, and a station built with it."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from handover_drake.grasp.classifier import GraspClassifier
from handover_drake.grasp.pose_estimation import estimate_object_pose
from handover_drake.grasp.target_refinement import keypoint_clearance, palm_gap, refined_object_pose
from handover_drake.hand import human_hand
from handover_drake.hand.keypoints import KEYPOINT_INDEX
from handover_drake.hand.receivers import GraspHabit, get_receiver
from handover_drake.hand.receivers.human_right import joint_angles
from handover_drake.hand.receivers.human_hand_sdf import R_BH
from handover_drake.hand.topologies import TOPOLOGIES, get_topology
from handover_drake.station.builder import MakeHandoverStation, receiver_waiting_positions
from handover_drake.station.object_holds import AR10_PRESENT_POSTURE
from handover_drake.station.scenario import LoadScenario

HUMAN = get_receiver("human_right")


def test_every_joint_is_an_actuated_servo_and_none_is_coupled():
    kinematics = HUMAN.kinematics()
    assert kinematics.plant.num_positions() == kinematics.plant.num_actuators() == HUMAN.num_actuated == 21
    assert not HUMAN.coupled_joints


def test_the_model_poses_like_the_human_hand_model():
    rng = np.random.default_rng(0)
    kinematics = HUMAN.kinematics()
    lengths, bases = human_hand.reference_shape(1)
    target = (KEYPOINT_INDEX["index_tip"], KEYPOINT_INDEX["middle_tip"])
    for _ in range(10):
        finger = np.column_stack([rng.uniform(-15, 15, 4), rng.uniform(0, 60, (4, 3))])
        thumb = np.array([rng.uniform(60, 100), rng.uniform(0, 50), rng.uniform(-30, 30),
                          rng.uniform(0, 50), rng.uniform(0, 60)])
        expected_H = human_hand.hand_keypoints(lengths, bases, finger[None], thumb[None], np.array([target]))[0]
        posed = kinematics.keypoints(joint_angles(finger, thumb, target))
        np.testing.assert_allclose(posed, expected_H @ R_BH.T, atol=1e-8)


def test_keypoints_come_out_in_mano_order():
    keypoints = HUMAN.kinematics().keypoints(np.zeros(21))
    # at rest: the wrist at the origin, each finger straight from its MCP towards +z, the thumb on the radial side
    np.testing.assert_allclose(keypoints[KEYPOINT_INDEX["wrist"]], 0.0, atol=1e-12)
    for finger in ("index", "middle", "ring", "little"):
        chain = [keypoints[KEYPOINT_INDEX[f"{finger}_{joint}"]] for joint in ("mcp", "pip", "dip", "tip")]
        assert all(b[2] > a[2] for a, b in zip(chain, chain[1:]))
    xs = [keypoints[KEYPOINT_INDEX[f"{finger}_mcp"]][0] for finger in ("index", "middle", "ring", "little")]
    assert xs == sorted(xs) and keypoints[KEYPOINT_INDEX["thumb_tip"]][0] < xs[0]


def test_the_waiting_postures_read_as_their_topology():
    classifier = GraspClassifier.load_default()
    kinematics = HUMAN.kinematics()
    codes = list(TOPOLOGIES)
    predicted = classifier.classify(np.array([kinematics.keypoints(HUMAN.waiting_postures[c]) for c in codes]))[0]
    assert list(predicted) == codes
    rng = np.random.default_rng(1)
    hands = [(code, HUMAN.sample_posture(code, rng)[0]) for code in codes for _ in range(20)]
    read = classifier.classify(np.array([kinematics.keypoints(q) for _, q in hands]))[0]
    share = np.mean([r == code for r, (code, _) in zip(read, hands)])
    # persons the shapes' fit never saw (benchmarks/receiver_postures.py --variants 50 --variant-seed 1: 98 %)
    assert share >= 0.9, f"{share:.1%} of sampled waiting hands read as their topology"


def test_closing_flexes_every_finger_and_a_habit_leaves_the_abductions():
    for code in TOPOLOGIES:
        waiting, closed = HUMAN.template_postures(code)
        flexions = [HUMAN.actuated_joints.index(j) for j in HUMAN.flexion_joints if not j.startswith("thumb")]
        assert np.all(closed[flexions] > waiting[flexions])
    offsets = HUMAN.habit_offsets(GraspHabit(flexion_bias=0.1))
    assert offsets[HUMAN.actuated_joints.index("middle_abduction")] == 0.0
    assert offsets[HUMAN.actuated_joints.index("middle_pip")] == 0.1


@pytest.mark.parametrize("topology", ["wh", "wp"])
def test_the_wraps_targets_sit_against_the_palm_clear_of_the_hand(topology):
    # the fits seat the object against the palm (the nearest seat with a way in), > 10 mm nearer than eq. 1's point
    keypoints = HUMAN.kinematics().keypoints(HUMAN.waiting_postures[topology])
    object_name = get_topology(topology).object_name
    X_WO = refined_object_pose(keypoints, topology, receiver=HUMAN)
    seated = palm_gap(X_WO, keypoints, object_name, HUMAN.palm)
    assert seated < palm_gap(estimate_object_pose(keypoints, get_topology(topology)), keypoints, object_name,
                             HUMAN.palm) - 0.01
    assert keypoint_clearance(X_WO, keypoints, object_name, HUMAN.palm) >= 0.0


@pytest.mark.parametrize("topology", ["wc", "wt"])
def test_a_station_with_the_human_receiver_builds_and_rests(topology):
    scenario = LoadScenario(scenario_text=f"{{topology: {topology}, receiver: human_right}}")
    station = MakeHandoverStation(scenario)
    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station)
    plant = station.plant()
    X_WO = plant.EvalBodyPoseInWorld(plant.GetMyContextFromRoot(station.CreateDefaultContext()),
                                     station.handles.object_body)
    source = builder.AddSystem(ConstantValueSource(AbstractValue.Make(X_WO)))
    builder.Connect(source.get_output_port(), station.GetInputPort("sawyer.X_WO_desired"))
    simulator = Simulator(builder.Build())
    context = station.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    station.GetInputPort("ar10.position").FixValue(context, AR10_PRESENT_POSTURE)
    station.GetInputPort("receiver.position").FixValue(context, receiver_waiting_positions(scenario))
    simulator.AdvanceTo(0.3)
    assert np.all(np.isfinite(station.GetOutputPort("plant.state").Eval(context)))
    keypoints = np.asarray(station.GetOutputPort("receiver.keypoints").Eval(context)).reshape(21, 3)
    # the rested hand's keypoints are its waiting posture's, placed where the station puts the hand
    expected = HUMAN.kinematics().keypoints(HUMAN.waiting_postures[topology])
    X_WHand = scenario.X_WHand.GetDeterministicValue()
    np.testing.assert_allclose(keypoints, X_WHand.multiply(expected.T).T, atol=0.005)


def test_the_commands_and_the_env_select_a_receiver_by_name_or_short_name():
    from handover_drake.cli.demo import parse_args as demo_args
    from handover_drake.cli.evaluate import parse_args as evaluate_args
    from handover_drake.rl.env_config import HandoverEnvConfig

    assert demo_args(["--receiver", "human"]).receiver == "human_right"
    assert demo_args([]).receiver is None
    settings = evaluate_args(["shipped", "--receiver", "human", "--fidelity", "kinematic"])
    assert settings.receiver == "human_right"
    assert settings.trial_env_config(HandoverEnvConfig()).receiver == "human_right"
    assert HandoverEnvConfig(receiver="human").validated().receiver == "human_right"
    with pytest.raises(ValueError, match="unknown receiver 'paw'"):
        HandoverEnvConfig(receiver="paw").validated()
    with pytest.raises(SystemExit):
        demo_args(["--receiver", "paw"])


def test_the_kinematic_env_runs_with_the_human_receiver():
    from handover_drake.rl.envs.handover_env import HandoverEnv

    env = HandoverEnv(fidelity="kinematic", topologies=("wc",), receiver="human")
    observation, info = env.reset(seed=3)
    assert env.episode.waiting_posture.shape == (HUMAN.num_actuated,)
    observation, reward, *_ = env.step(env.action_space.sample() * 0.0)
    assert np.all(np.isfinite(observation)) and np.isfinite(reward)
