"""The Sawyer and AR10 SDFs against the reference numbers (robot_kinematics.md §1, §2)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from pydrake.geometry import Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import PdControllerGains, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from handover_drake.assets import add_package, model_url
from handover_drake.station.robots import (
    AR10_ACTUATED_JOINTS,
    AR10_COUPLED_JOINTS,
    AR10_HOLD,
    AR10_MODEL,
    AR10_OPEN,
    SAWYER_JOINTS,
    SAWYER_MODEL,
    SAWYER_NAMED_POSES,
    ar10_joint_positions,
    check_within_limits,
    joint_limits,
    set_default_joint_positions,
)

PLANT_CONFIG = MultibodyPlantConfig(time_step=0.002, discrete_contact_approximation="lagged")

# reference §1.1: lower, upper, velocity, effort
SAWYER_LIMITS = {
    "right_j0": (-3.0503, 3.0503, 1.74, 80.0),
    "right_j1": (-3.8095, 2.2736, 1.328, 80.0),
    "right_j2": (-3.0426, 3.0426, 1.957, 40.0),
    "right_j3": (-3.0439, 3.0439, 1.957, 40.0),
    "right_j4": (-2.9761, 2.9761, 3.485, 9.0),
    "right_j5": (-2.9761, 2.9761, 3.485, 9.0),
    "right_j6": (-4.7124, 4.7124, 4.545, 9.0),
}
SAWYER_DAMPING = dict(zip([f"right_j{i}" for i in range(7)], (10.0, 5.0, 5.0, 1.0, 2.0, 1.0, 1.0)))  # xacro gazebo table
# reference §2.2 [derived], wrist_plate frame, q = 0 (DIP at its coupled 0.16).
AR10_CENTRE_LINES = {  # finger: (MCP, PIP, DIP, fingertip)
    1: ((0.0170, 0.0035, 0.1281), (0.0170, 0.0036, 0.1731), (0.0170, 0.0036, 0.2031), (0.0165, 0.0068, 0.2229)),
    2: ((-0.0041, 0.0035, 0.1382), (-0.0041, 0.0036, 0.1831), (-0.0041, 0.0036, 0.2131), (-0.0043, 0.0068, 0.2329)),
    3: ((-0.0255, 0.0035, 0.1482), (-0.0255, 0.0036, 0.1931), (-0.0255, 0.0036, 0.2231), (-0.0260, 0.0068, 0.2429)),
    4: ((-0.0465, 0.0035, 0.1432), (-0.0465, 0.0036, 0.1881), (-0.0465, 0.0036, 0.2181), (-0.0470, 0.0068, 0.2379)),
}
AR10_FINGER_LINKS = {1: "little", 2: "ring", 3: "middle", 4: "index"}
AR10_JOINT_NAMES = (*AR10_ACTUATED_JOINTS, *AR10_COUPLED_JOINTS)


def _parse(plant, file_name):
    parser = add_package(Parser(plant))
    parser.SetStrictParsing()  # any parser warning fails the test
    return parser.AddModels(url=model_url(file_name))[0]


@pytest.fixture(scope="module")
def station():
    """Sawyer welded to the world at `base`, AR10 `mount` welded to Sawyer `right_hand`."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(PLANT_CONFIG, builder)
    sawyer = _parse(plant, "sawyer.sdf")
    ar10 = _parse(plant, "ar10_right.sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", sawyer))
    plant.WeldFrames(plant.GetFrameByName("right_hand", sawyer), plant.GetFrameByName("mount", ar10))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return SimpleNamespace(
        plant=plant,
        scene_graph=scene_graph,
        sawyer=sawyer,
        ar10=ar10,
        diagram=diagram,
        context=context,
        plant_context=plant.GetMyMutableContextFromRoot(context),
    )


def _set_ar10(s, q_actuated):
    for name, value in ar10_joint_positions(q_actuated).items():
        s.plant.GetJointByName(name, s.ar10).set_angle(s.plant_context, value)


def _relative(s, model, frame_a, frame_b):
    plant = s.plant
    return plant.CalcRelativeTransform(
        s.plant_context, plant.GetFrameByName(frame_a, model), plant.GetFrameByName(frame_b, model)
    )


def _query(s):
    return s.scene_graph.get_query_output_port().Eval(s.scene_graph.GetMyContextFromRoot(s.context))


def test_model_names_and_sawyer_joint_table(station):
    plant = station.plant
    assert plant.GetModelInstanceName(station.sawyer) == SAWYER_MODEL
    assert plant.GetModelInstanceName(station.ar10) == AR10_MODEL
    assert plant.num_positions(station.sawyer) == 7
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(station.sawyer)]
    assert [a.name() for a in actuators] == list(SAWYER_JOINTS)
    for actuator in actuators:
        lower, upper, velocity, effort = SAWYER_LIMITS[actuator.name()]
        joint = actuator.joint()
        assert joint.position_lower_limits()[0] == pytest.approx(lower)
        assert joint.position_upper_limits()[0] == pytest.approx(upper)
        assert joint.velocity_upper_limits()[0] == pytest.approx(velocity)
        assert joint.velocity_lower_limits()[0] == pytest.approx(-velocity)
        assert actuator.effort_limit() == pytest.approx(effort)
        np.testing.assert_allclose(joint.revolute_axis(), [0, 0, 1])
        assert joint.default_damping() == pytest.approx(SAWYER_DAMPING[joint.name()])
    assert plant.GetJointByName("head_pan", station.sawyer).num_velocities() == 0


@pytest.mark.parametrize(
    "pose, p_expected, z_expected",
    [
        ("zero", (1.0155, 0.1603, 0.317), (1.0, 0.0, 0.0)),
        ("neutral", (0.44960, 0.16030, 0.21575), (0.001, 0.0, -1.0)),
    ],
)
def test_sawyer_flange_forward_kinematics(station, pose, p_expected, z_expected):
    q = np.zeros(7) if pose == "zero" else SAWYER_NAMED_POSES[pose]
    station.plant.SetPositions(station.plant_context, station.sawyer, q)
    X_BH = _relative(station, station.sawyer, "base", "right_hand")
    np.testing.assert_allclose(X_BH.translation(), p_expected, atol=1e-3)
    np.testing.assert_allclose(X_BH.rotation().matrix()[:, 2], z_expected, atol=2e-3)


def test_ar10_joints_actuators_and_limits(station):
    plant, ar10 = station.plant, station.ar10
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(ar10)]
    assert [a.name() for a in actuators] == list(AR10_ACTUATED_JOINTS)
    assert [a.joint().name() for a in actuators] == list(AR10_ACTUATED_JOINTS)
    assert plant.num_positions(ar10) == 14
    for tip in AR10_COUPLED_JOINTS:  # coupled DIPs: revolute, unactuated
        assert plant.GetJointByName(tip, ar10).num_velocities() == 1
        assert not plant.HasJointActuatorNamed(tip, ar10)
    lower, upper = joint_limits(plant, ar10, AR10_ACTUATED_JOINTS)
    np.testing.assert_allclose(lower, [0.85, 0.34] + [0.17] * 8)
    np.testing.assert_allclose(upper, [2.15, 1.5] + [1.57] * 8)
    for actuator in actuators:
        assert actuator.joint().velocity_upper_limits()[0] == pytest.approx(0.5)
        assert actuator.effort_limit() == pytest.approx(1000.0)
    # the four DIP couplers are the only constraints of the whole station
    assert plant.num_constraints() == 4


def test_ar10_centre_lines_match_reference(station):
    _set_ar10(station, np.zeros(10))  # DIPs at their coupled 0.16
    for finger, (mcp, pip, dip, tip) in AR10_CENTRE_LINES.items():
        name = AR10_FINGER_LINKS[finger]
        for frame, expected in (
            (f"{name}_proximal", mcp),
            (f"{name}_intermediate", pip),
            (f"{name}_distal", dip),
            (f"fingertip{finger}", tip),
        ):
            p = _relative(station, station.ar10, "wrist_plate", frame).translation()
            np.testing.assert_allclose(p, expected, atol=1.5e-3, err_msg=frame)
    thumbtip = _relative(station, station.ar10, "wrist_plate", "thumbtip").translation()
    np.testing.assert_allclose(thumbtip, (-0.1300, 0.0039, 0.0919), atol=1.5e-3)
    _set_ar10(station, AR10_OPEN)  # at the open limits
    thumbtip = _relative(station, station.ar10, "wrist_plate", "thumbtip").translation()
    np.testing.assert_allclose(thumbtip, (-0.0927, 0.0702, 0.1002), atol=1.5e-3)


def test_ar10_fingers_point_along_flange_approach(station):
    X_HW = station.plant.CalcRelativeTransform(
        station.plant_context,
        station.plant.GetFrameByName("right_hand", station.sawyer),
        station.plant.GetFrameByName("wrist_plate", station.ar10),
    )
    np.testing.assert_allclose(X_HW.rotation().matrix(), np.eye(3), atol=1e-12)
    assert X_HW.translation()[2] > 0.0


def test_every_body_has_positive_mass_and_valid_inertia(station):
    plant = station.plant
    for model in (station.sawyer, station.ar10):
        for index in plant.GetBodyIndices(model):
            body = plant.get_body(index)
            inertia = body.default_spatial_inertia()
            assert body.default_mass() > 0.0, body.name()
            assert inertia.IsPhysicallyValid(), body.name()
    arm_bodies = [plant.get_body(i) for i in plant.GetBodyIndices(station.sawyer)]
    sawyer_arm = sum(body.default_mass() for body in arm_bodies if body.name() != "base")
    assert sawyer_arm == pytest.approx(20.7345, abs=1e-3)  # reference §1.3, arm + head
    hand = sum(plant.get_body(i).default_mass() for i in plant.GetBodyIndices(station.ar10))
    assert 0.5 <= hand <= 1.0


@pytest.mark.parametrize("pose", ["zero", "neutral"])
@pytest.mark.parametrize("hand", ["open", "hold"])
def test_no_self_contact(station, pose, hand):
    q = np.zeros(7) if pose == "zero" else SAWYER_NAMED_POSES[pose]
    station.plant.SetPositions(station.plant_context, station.sawyer, q)
    _set_ar10(station, AR10_OPEN if hand == "open" else AR10_HOLD)
    query = _query(station)
    inspector = query.inspector()
    pairs = [(inspector.GetName(p.id_A), inspector.GetName(p.id_B)) for p in query.ComputePointPairPenetration()]
    assert pairs == []
    # the check is not vacuous: the arm keeps collision geometry next to the hand
    assert query.ComputeSignedDistancePairwiseClosestPoints(0.2), "no collision pair left unfiltered"


def test_collision_filters_keep_the_pedestal_and_other_models_active(station):
    plant, inspector = station.plant, station.scene_graph.model_inspector()

    def filtered(model_a, body_a, model_b, body_b):
        (a,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body_a, model_a))[:1]
        (b,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body_b, model_b))[:1]
        return inspector.CollisionFiltered(a, b)

    sawyer, ar10 = station.sawyer, station.ar10
    assert filtered(sawyer, "right_l2", sawyer, "right_l5")
    assert filtered(sawyer, "base", sawyer, "right_l1")
    assert not filtered(sawyer, "base", sawyer, "right_l5")
    assert filtered(ar10, "index_distal", ar10, "thumb_distal")
    assert filtered(sawyer, "right_l6", ar10, "adapter")  # welded neighbours
    assert not filtered(sawyer, "right_l5", ar10, "index_distal")
    assert not filtered(sawyer, "base", ar10, "wrist_plate")


def test_hold_pose_closes_on_a_5cm_sphere_at_grasp():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(PLANT_CONFIG, builder)
    ar10 = _parse(plant, "ar10_right.sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("mount", ar10))
    ball = plant.AddRigidBody("ball", plant.AddModelInstance("object"), SpatialInertia.SolidSphereWithMass(0.1, 0.025))
    plant.RegisterCollisionGeometry(ball, RigidTransform(), Sphere(0.025), "ball", CoulombFriction(0.5, 0.5))
    set_default_joint_positions(plant, ar10, ar10_joint_positions(AR10_HOLD))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    X_WG = plant.GetFrameByName("grasp", ar10).CalcPoseInWorld(plant_context)
    plant.SetFreeBodyPose(plant_context, ball, X_WG)  # a free ball, so no weld filters it
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    inspector = query.inspector()
    closest = {}
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(0.05):
        names = {inspector.GetName(pair.id_A), inspector.GetName(pair.id_B)}
        if "object::ball" in names:
            (other,) = names - {"object::ball"}
            closest[other] = pair.distance
    for tip in ("thumb_tip", "little_fingertip", "ring_fingertip", "middle_fingertip", "index_fingertip"):
        assert 0.0 <= closest[f"ar10::{tip}"] <= 0.004, tip
    assert min(closest.values()) >= 0.0
    assert 0.005 <= closest["ar10::palm"] <= 0.015


def test_dip_follows_coupling_when_pip_is_held_by_pd():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(PLANT_CONFIG, builder)
    ar10 = _parse(plant, "ar10_right.sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("mount", ar10))
    for name in AR10_ACTUATED_JOINTS:
        plant.GetJointActuatorByName(name, ar10).set_controller_gains(PdControllerGains(p=2.0, d=0.05))
    plant.Finalize()
    q_desired = np.array([1.2, 0.8, 0.5, 0.6, 0.7, 0.9, 1.0, 1.2, 1.3, 1.5])
    source = builder.AddSystem(ConstantVectorSource(np.concatenate([q_desired, np.zeros(10)])))
    builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(ar10))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(10)))
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port(ar10))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.5)
    plant_context = plant.GetMyContextFromRoot(simulator.get_context())
    angle = {name: plant.GetJointByName(name, ar10).get_angle(plant_context) for name in AR10_JOINT_NAMES}
    for tip, pip in AR10_COUPLED_JOINTS.items():
        assert angle[pip] == pytest.approx(q_desired[AR10_ACTUATED_JOINTS.index(pip)], abs=0.02)
        assert angle[tip] == pytest.approx(0.49 * angle[pip] + 0.16, abs=1e-3), tip


def test_joint_limit_checks(station):
    plant, sawyer = station.plant, station.sawyer
    check_within_limits(plant, sawyer, SAWYER_JOINTS, SAWYER_NAMED_POSES["neutral"])
    check_within_limits(plant, station.ar10, AR10_ACTUATED_JOINTS, AR10_OPEN)
    check_within_limits(plant, station.ar10, AR10_ACTUATED_JOINTS, AR10_HOLD)
    q = np.array(SAWYER_NAMED_POSES["neutral"])
    q[1] = 2.5
    with pytest.raises(ValueError, match=r"right_j1.*2\.5.*-3\.8095, 2\.2736"):
        check_within_limits(plant, sawyer, SAWYER_JOINTS, q)
    with pytest.raises(ValueError, match="no joint named 'servo10'"):
        joint_limits(plant, station.ar10, ["servo10"])
    with pytest.raises(ValueError, match="expected 7 joint values"):
        check_within_limits(plant, sawyer, SAWYER_JOINTS, q[:6])
