"""``Receiver``: everything the package knows about one receiver hand, and what follows from it.

A receiver hand is a right hand in an SDF (``models/sdf/``) whose root link ``base_link`` is
the wrist (fingers +z, palm normal +y), with a model frame ``kp_<name>`` per keypoint of
``hand.keypoints.KEYPOINT_NAMES`` (each finger's frames with +x along the bone to the next
keypoint: the retargeting's direction costs rely on it). Its actuated joints are position
servos (PD actuators); coupled joints, if any, follow one actuated joint each
(``q = multiplier * q_leader``, coupler constraints in the SDF, so the plant must be discrete
with the SAP family). Postures are vectors of the actuated joints in ``actuated_joints``
order. A receiver's module (``hand/receivers/<name>.py``) builds its ``RECEIVER`` from its
data; ``hand.receivers.get_receiver`` finds it by name.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    DiscreteContactApproximation,
    MultibodyPlant,
)
from pydrake.multibody.tree import Frame, ModelInstanceIndex, PdControllerGains
from pydrake.systems.framework import DiagramBuilder

from handover_drake.assets import add_package, model_url
from handover_drake.hand.keypoints import KEYPOINT_NAMES
from handover_drake.hand.topologies import get_topology

KEYPOINT_FRAMES: tuple[str, ...] = tuple(f"kp_{name}" for name in KEYPOINT_NAMES)
BASE_LINK = "base_link"


@dataclass(frozen=True)
class PalmGeometry:
    """The receiver's palm as the target refinement models it from the keypoints (metres):
    ``depth``: the palm's surface in front of the plane of the wrist and knuckle keypoints;
    ``finger_radius``: a finger's half thickness; the radial edge strip beside the index
    knuckle: ``radial_extent`` out, ``edge_length`` long, ``edge_depth`` in front, balls of
    ``edge_radius`` (``grasp.target_refinement.palm_edge_points``)."""

    depth: float
    finger_radius: float
    radial_extent: float
    edge_length: float
    edge_depth: float
    edge_radius: float


@dataclass(frozen=True)
class TargetFit:
    """How the target refinement (``grasp.target_refinement.refined_object_pose``) moves one topology's
    eq. 1 pose in this receiver's hand: ``offset_T`` (m, in T) before the clearance, then, with a
    ``seat_gap`` (m; None: not seated), toward the palm to that gap, turning about the palm normal by
    up to ``seat_tilt_deg``. The default: eq. 1's pose, only cleared of the fingers."""

    offset_T: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seat_gap: float | None = None
    seat_tilt_deg: float = 0.0


@dataclass(frozen=True)
class RetargetTuning:
    """The retargeting's fitted weights for this receiver (``hand.retarget``): per square metre of
    keypoint position error (fingers, thumb), per unit of (1 - cos) of a bone's angle (fingers,
    thumb), per square radian of an actuated joint's distance from the waiting posture
    (``template_prior_weight``), and the rounds of re-fitting the rotation."""

    finger_position_weight: float
    thumb_position_weight: float
    finger_direction_weight: float
    thumb_direction_weight: float
    template_prior_weight: float
    alignment_rounds: int


@dataclass(frozen=True)
class GraspHabit:
    """One person's way of shaping a grasp: constant offsets (rad) plus per-trial noise.

    ``flexion_bias`` is added to every flexion joint (the receiver's ``flexion_joints``), ``spread`` to the spread joint,
    ``thumb_opposition`` to the opposition joint, identically in the waiting and the closed
    posture; ``noise_std`` is the std of the independent per-joint, per-trial noise.
    """

    flexion_bias: float = 0.0
    spread: float = 0.0
    thumb_opposition: float = 0.0
    noise_std: float = 0.0

    @classmethod
    def sample(cls, rng: np.random.Generator) -> "GraspHabit":
        """A random person: offsets ~ N(0, 0.06 rad), noise std ~ U(0.01, 0.04) rad."""
        return cls(
            flexion_bias=float(rng.normal(0.0, 0.06)),
            spread=float(rng.normal(0.0, 0.06)),
            thumb_opposition=float(rng.normal(0.0, 0.06)),
            noise_std=float(rng.uniform(0.01, 0.04)),
        )


@dataclass(frozen=True)
class Receiver:
    """A receiver hand (module docstring): its model, joints, postures and fitted constants.

    ``name``: the registry's name (``Scenario.receiver``); ``model_name``: the SDF's model
    instance; ``sdf``: the file in ``models/sdf``; ``actuated_joints`` with their
    ``joint_limits`` (rad); ``coupled_joints``: joint -> (actuated joint it follows,
    multiplier); ``fingertip_frames``: finger -> the frame at its tip pad; ``pd_kp``/``pd_kd``:
    the servos' default gains; ``waiting_postures``/``closed_postures``: topology code ->
    posture (the open hand shaped as the topology / closed on its object);
    ``opposition_joint``/``spread_joint``: the joints a ``GraspHabit`` offsets apart from the
    flexions; ``palm``, ``retarget_tuning``: its fitted constants; ``skin_hue_range``: the
    OpenCV hue range (0..180) of its rendered material, for the rendered-hand detector;
    ``flexion_joints``: the joints a habit's flexion bias moves (None: every actuated joint but
    the opposition and the spread joint).
    """

    name: str
    model_name: str
    sdf: str
    actuated_joints: tuple[str, ...]
    joint_limits: Mapping[str, tuple[float, float]]
    coupled_joints: Mapping[str, tuple[str, float]]
    fingertip_frames: Mapping[str, str]
    pd_kp: float
    pd_kd: float
    waiting_postures: Mapping[str, np.ndarray]
    closed_postures: Mapping[str, np.ndarray]
    opposition_joint: str
    spread_joint: str
    palm: PalmGeometry
    retarget_tuning: RetargetTuning
    skin_hue_range: tuple[int, int]
    flexion_joints: tuple[str, ...] | None = None
    target_fits: Mapping[str, TargetFit] = field(default_factory=dict)
    lower: np.ndarray = field(init=False, repr=False)
    upper: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "lower", np.array([self.joint_limits[j][0] for j in self.actuated_joints]))
        object.__setattr__(self, "upper", np.array([self.joint_limits[j][1] for j in self.actuated_joints]))

    @property
    def num_actuated(self) -> int:
        return len(self.actuated_joints)

    @property
    def sdf_url(self) -> str:
        return model_url(self.sdf)

    def add_to(self, plant: MultibodyPlant, model_name: str | None = None) -> ModelInstanceIndex:
        """Adds the hand to ``plant`` (not yet finalized) and returns its model instance.

        A hand with coupled joints needs a discrete plant with the SAP family (``lagged`` or
        ``sap``); any other plant raises ValueError, because Drake would otherwise drop the
        couplings. ``model_name`` renames the instance (default ``model_name``).
        """
        approximation = plant.get_discrete_contact_approximation()
        if self.coupled_joints and (plant.time_step() <= 0 or approximation not in (
                DiscreteContactApproximation.kLagged, DiscreteContactApproximation.kSap)):
            raise ValueError(
                f"the receiver {self.name} needs a discrete MultibodyPlant with discrete_contact_approximation "
                f"'lagged' or 'sap' for its coupler constraints; got time_step={plant.time_step()}, "
                f"approximation={approximation}")
        parser = add_package(Parser(plant, model_name) if model_name else Parser(plant))
        (instance,) = parser.AddModels(url=self.sdf_url)
        return instance

    def set_pd_gains(self, plant: MultibodyPlant, model_instance: ModelInstanceIndex,
                     kp: float | None = None, kd: float | None = None) -> None:
        """Makes the actuators PD position servos (before Finalize), gains default ``pd_kp``/``pd_kd``;
        after Finalize drive them through ``plant.get_desired_state_input_port(model_instance)``
        (``desired_state``)."""
        for name in self.actuated_joints:
            actuator = plant.GetJointActuatorByName(name, model_instance)
            actuator.set_controller_gains(PdControllerGains(p=self.pd_kp if kp is None else kp,
                                                            d=self.pd_kd if kd is None else kd))

    def desired_state(self, plant: MultibodyPlant, model_instance: ModelInstanceIndex,
                      q_actuated: Sequence[float]) -> np.ndarray:
        """The desired-state vector (positions then zero velocities, actuator order) holding ``q_actuated``."""
        q = self.as_actuated(q_actuated)
        names = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices(model_instance)]
        order = [self.actuated_joints.index(name) for name in names]
        return np.concatenate([q[order], np.zeros(len(order))])

    def joint_angles(self, q_actuated: Sequence[float]) -> dict[str, float]:
        """Every joint angle (actuated and coupled) of the actuated vector."""
        angles = dict(zip(self.actuated_joints, (float(v) for v in self.as_actuated(q_actuated))))
        for joint, (leader, multiplier) in self.coupled_joints.items():
            angles[joint] = multiplier * angles[leader]
        return angles

    def position_places(self, plant: MultibodyPlant, model_instance: ModelInstanceIndex) -> np.ndarray:
        """Where each joint of ``joint_angles`` (its order) sits in ``model_instance``'s positions
        (``plant.GetPositions(context, model_instance)``): ``set_posture``'s ``places``."""
        places = list(plant.GetPositionsFromArray(model_instance, np.arange(plant.num_positions())).astype(int))
        return np.array([places.index(plant.GetJointByName(joint, model_instance).position_start())
                         for joint in self.joint_angles(np.zeros(self.num_actuated))])

    def set_posture(self, plant: MultibodyPlant, plant_context, model_instance: ModelInstanceIndex,
                    q_actuated: Sequence[float] | Mapping[str, float], places: np.ndarray | None = None) -> None:
        """Sets every joint angle of the hand in ``plant_context`` so the couplings hold exactly:
        joint by joint, or with ``places`` (``position_places`` of this plant and instance, which a
        caller setting postures often keeps) as one ``SetPositions`` of the instance."""
        if isinstance(q_actuated, Mapping):
            q_actuated = [q_actuated[name] for name in self.actuated_joints]
        angles = self.joint_angles(q_actuated)
        if places is None:
            for joint, angle in angles.items():
                plant.GetJointByName(joint, model_instance).set_angle(plant_context, angle)
            return
        positions = plant.GetPositions(plant_context, model_instance)
        positions[places] = list(angles.values())
        plant.SetPositions(plant_context, model_instance, positions)

    def keypoints(self, plant: MultibodyPlant, plant_context, model_instance: ModelInstanceIndex,
                  frame_E: Frame | None = None) -> np.ndarray:
        """The 21 keypoints (KEYPOINT_NAMES order), (21, 3) metres, in the world or in ``frame_E``."""
        frame_E = plant.world_frame() if frame_E is None else frame_E
        return np.array([plant.GetFrameByName(name, model_instance).CalcPose(plant_context, frame_E).translation()
                         for name in KEYPOINT_FRAMES])

    def as_actuated(self, q_actuated: Sequence[float]) -> np.ndarray:
        """``q_actuated`` as an array; ValueError naming the joints for another length."""
        q = np.asarray(q_actuated, dtype=float)
        if q.shape != (self.num_actuated,):
            raise ValueError(f"expected the {self.num_actuated} actuated joint angles of {self.name} "
                             f"{self.actuated_joints}; got shape {q.shape}")
        return q

    def template_postures(self, topology: str) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the (waiting, closed) templates of ``topology``; ValueError if unknown."""
        code = get_topology(topology).code
        return self.waiting_postures[code].copy(), self.closed_postures[code].copy()

    def target_fit(self, topology) -> TargetFit:
        """The ``TargetFit`` of ``topology`` (a code or a record) in this hand; the default fit for a
        topology this hand has none of."""
        return self.target_fits.get(get_topology(topology).code, TargetFit())

    def habit_offsets(self, habit: GraspHabit) -> np.ndarray:
        """The habit's constant offsets, one per actuated joint."""
        flexions = self.flexion_joints if self.flexion_joints is not None else [
            name for name in self.actuated_joints if name not in (self.opposition_joint, self.spread_joint)]
        offset = np.array([habit.flexion_bias if name in flexions else 0.0 for name in self.actuated_joints])
        offset[self.actuated_joints.index(self.opposition_joint)] = habit.thumb_opposition
        offset[self.actuated_joints.index(self.spread_joint)] = habit.spread
        return offset

    def sample_posture(self, topology: str, rng: np.random.Generator,
                       habit: GraspHabit | None = None) -> tuple[np.ndarray, np.ndarray]:
        """One trial's (waiting_q, closed_q) within the joint limits: the templates moved by ``habit``
        (None draws a new person from ``rng``) and one draw of its noise, the same for both, so the
        closing motion keeps the template's shape."""
        waiting, closed = self.template_postures(topology)
        if habit is None:
            habit = GraspHabit.sample(rng)
        shift = self.habit_offsets(habit) + rng.normal(0.0, habit.noise_std, self.num_actuated)
        return np.clip(waiting + shift, self.lower, self.upper), np.clip(closed + shift, self.lower, self.upper)

    def kinematics(self) -> "ReceiverKinematics":
        return ReceiverKinematics(self)


class ReceiverKinematics:
    """Forward kinematics of a receiver hand alone (base_link welded to the world), for posture work.

    ``keypoints(q_actuated)`` returns the (21, 3) keypoints in the base_link frame (the
    couplings applied exactly). No ports: a plain helper around its own finalized
    MultibodyPlant (``plant``, ``model_instance``, ``context``) and its SceneGraph
    (``scene_graph``, for the hand's shapes); ``receiver`` is the hand.
    """

    def __init__(self, receiver: Receiver) -> None:
        self.receiver = receiver
        plant, self.scene_graph = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.002)
        plant.set_discrete_contact_approximation(DiscreteContactApproximation.kLagged)
        self.model_instance = receiver.add_to(plant)
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BASE_LINK, self.model_instance))
        plant.Finalize()
        self.plant = plant
        self.context = plant.CreateDefaultContext()

    def keypoints(self, q_actuated: Sequence[float]) -> np.ndarray:
        self.receiver.set_posture(self.plant, self.context, self.model_instance, q_actuated)
        return self.receiver.keypoints(self.plant, self.context, self.model_instance)
