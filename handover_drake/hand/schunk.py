"""The Schunk SVH right hand (it plays the human receiver): joint names and the keypoint map.

Model ``models/sdf/schunk_svh_right.sdf`` (model name ``schunk_svh_right``), root link
``base_link`` = the mounting face: fingers point +z, the palm normal is +y, the index is
at -x, the little finger at +x, the thumb at -x/+y.

Joints. The 9 actuated joints, in the SVH driver's order, are SCHUNK_ACTUATED_JOINTS.
The 10 coupled joints follow one of them, ``q_coupled = multiplier * q_actuated``
(SCHUNK_COUPLED_JOINTS); in Drake they are coupler constraints, so the plant must be
discrete with the SAP family (e.g. ``MultibodyPlantConfig(time_step=0.002,
discrete_contact_approximation="lagged")``), and they have no actuator.

Keypoint map (21 MANO/FreiHAND keypoints, ``KEYPOINT_NAMES`` order), each a model frame
``kp_<name>`` fixed to an SVH link (URDF link names of the SCHUNK ros2 description):

====================  =======================  ==============================
keypoint              SVH link (origin)        at q = 0 in base_link (m)
====================  =======================  ==============================
wrist                 base_link                (0, 0, 0)
thumb cmc/mcp/ip      a / b / c                (-0.0169, 0.0250, 0.0444) ...
thumb tip             c + 0.0275 x             (-0.1044, 0.0405, 0.1022)
index mcp/pip/dip     l / p / t                (-0.025, -0.0131, 0.110) ...
index tip             t + 0.014 x              (-0.025, -0.0131, 0.198)
middle mcp/pip/dip    k / o / s                (0, -0.0131, 0.110) ...
middle tip            s + 0.014 x              (0, -0.0131, 0.206)
ring mcp/pip/dip      j / n / r                (0.0223, -0.0131, 0.103) ...
ring tip              r + 0.014 x              (0.0223, -0.0131, 0.199)
little mcp/pip/dip    i / m / q                (0.0438, -0.0131, 0.0935) ...
little tip            q + 0.014 x              (0.0438, -0.0131, 0.174)
====================  =======================  ==============================

The tips are the dex-urdf mid-pad points; the same points are also the frames
``thtip, fftip, mftip, rftip, lftip`` (SCHUNK_FINGERTIP_FRAMES).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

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

SCHUNK_MODEL: str = "schunk_svh_right"
SCHUNK_SDF: str = "schunk_svh_right.sdf"
SCHUNK_BASE_LINK: str = "base_link"

SCHUNK_ACTUATED_JOINTS: tuple[str, ...] = (
    "Thumb_Flexion",
    "Thumb_Opposition",
    "Index_Finger_Distal",
    "Index_Finger_Proximal",
    "Middle_Finger_Distal",
    "Middle_Finger_Proximal",
    "Ring_Finger",
    "Pinky",
    "Finger_Spread",
)

# coupled joint -> (actuated joint it follows, multiplier); offsets are all 0.
SCHUNK_COUPLED_JOINTS: dict[str, tuple[str, float]] = {
    "j3": ("Thumb_Flexion", 1.01511),
    "j4": ("Thumb_Flexion", 1.44889),
    "j12": ("Ring_Finger", 1.3588),
    "j13": ("Pinky", 1.35880),
    "j14": ("Index_Finger_Distal", 1.0450),
    "j15": ("Middle_Finger_Distal", 1.0454),
    "j16": ("Ring_Finger", 1.42093),
    "j17": ("Pinky", 1.42307),
    "index_spread": ("Finger_Spread", 0.5),
    "ring_spread": ("Finger_Spread", 0.5),
}

# (lower, upper) position limits of the actuated joints, rad (svh.urdf.xacro).
SCHUNK_JOINT_LIMITS: dict[str, tuple[float, float]] = {
    "Thumb_Flexion": (0.0, 0.9704),
    "Thumb_Opposition": (0.0, 0.9879),
    "Index_Finger_Distal": (0.0, 1.334),
    "Index_Finger_Proximal": (0.0, 0.79849),
    "Middle_Finger_Distal": (0.0, 1.334),
    "Middle_Finger_Proximal": (0.0, 0.79849),
    "Ring_Finger": (0.0, 0.98175),
    "Pinky": (0.0, 0.98175),
    "Finger_Spread": (0.0, 0.5829),
}
SCHUNK_LOWER: np.ndarray = np.array([SCHUNK_JOINT_LIMITS[j][0] for j in SCHUNK_ACTUATED_JOINTS])
SCHUNK_UPPER: np.ndarray = np.array([SCHUNK_JOINT_LIMITS[j][1] for j in SCHUNK_ACTUATED_JOINTS])

SCHUNK_KEYPOINT_FRAMES: tuple[str, ...] = tuple(f"kp_{name}" for name in KEYPOINT_NAMES)
SCHUNK_FINGERTIP_FRAMES: dict[str, str] = {
    "thumb": "thtip",
    "index": "fftip",
    "middle": "mftip",
    "ring": "rftip",
    "little": "lftip",
}

# Default PD gains of the position-controlled actuated joints (N m/rad, N m s/rad).
SCHUNK_PD_KP: float = 5.0
SCHUNK_PD_KD: float = 0.05


def add_schunk_hand(plant: MultibodyPlant, model_name: str | None = None) -> ModelInstanceIndex:
    """Adds the SVH hand to ``plant`` (not yet finalized) and returns its model instance.

    The coupled joints need a discrete plant with the SAP family (``lagged`` or ``sap``);
    any other plant raises ValueError, because Drake would otherwise drop the couplings.
    ``model_name`` renames the instance (default ``schunk_svh_right``).
    """
    approximation = plant.get_discrete_contact_approximation()
    if plant.time_step() <= 0 or approximation not in (
        DiscreteContactApproximation.kLagged,
        DiscreteContactApproximation.kSap,
    ):
        raise ValueError(
            "the Schunk SVH needs a discrete MultibodyPlant with discrete_contact_approximation "
            f"'lagged' or 'sap' for its coupler constraints; got time_step={plant.time_step()}, "
            f"approximation={approximation}"
        )
    parser = add_package(Parser(plant, model_name) if model_name else Parser(plant))
    (instance,) = parser.AddModels(url=model_url(SCHUNK_SDF))
    return instance


def set_schunk_pd_gains(
    plant: MultibodyPlant,
    model_instance: ModelInstanceIndex,
    kp: float = SCHUNK_PD_KP,
    kd: float = SCHUNK_PD_KD,
) -> None:
    """Makes the 9 actuators PD position servos (before Finalize).

    After Finalize, drive them through ``plant.get_desired_state_input_port(model_instance)``
    (positions then velocities of the actuated joints, in actuator order; see
    ``schunk_desired_state``).
    """
    for name in SCHUNK_ACTUATED_JOINTS:
        actuator = plant.GetJointActuatorByName(name, model_instance)
        actuator.set_controller_gains(PdControllerGains(p=kp, d=kd))


def _actuator_order(plant: MultibodyPlant, model_instance: ModelInstanceIndex) -> list[int]:
    """Index into SCHUNK_ACTUATED_JOINTS of each actuator of ``model_instance``, in plant order."""
    names = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices(model_instance)]
    return [SCHUNK_ACTUATED_JOINTS.index(name) for name in names]


def schunk_desired_state(
    plant: MultibodyPlant, model_instance: ModelInstanceIndex, q_actuated: Sequence[float]
) -> np.ndarray:
    """The desired-state vector (18) for the PD actuators holding ``q_actuated`` (driver order)."""
    q = _as_actuated(q_actuated)
    order = _actuator_order(plant, model_instance)
    return np.concatenate([q[order], np.zeros(len(order))])


def schunk_joint_angles(q_actuated: Sequence[float]) -> dict[str, float]:
    """All 19 joint angles (actuated and coupled) of the actuated 9-vector (driver order)."""
    q = _as_actuated(q_actuated)
    angles = dict(zip(SCHUNK_ACTUATED_JOINTS, (float(v) for v in q)))
    for joint, (leader, multiplier) in SCHUNK_COUPLED_JOINTS.items():
        angles[joint] = multiplier * angles[leader]
    return angles


def set_schunk_posture(
    plant: MultibodyPlant,
    plant_context,
    model_instance: ModelInstanceIndex,
    q_actuated: Sequence[float] | Mapping[str, float],
) -> None:
    """Sets every SVH joint angle in ``plant_context`` so the couplings hold exactly."""
    if isinstance(q_actuated, Mapping):
        q_actuated = [q_actuated[name] for name in SCHUNK_ACTUATED_JOINTS]
    for joint, angle in schunk_joint_angles(q_actuated).items():
        plant.GetJointByName(joint, model_instance).set_angle(plant_context, angle)


def schunk_keypoints(
    plant: MultibodyPlant,
    plant_context,
    model_instance: ModelInstanceIndex,
    frame_E: Frame | None = None,
) -> np.ndarray:
    """The 21 keypoints (KEYPOINT_NAMES order), (21, 3) metres, in the world or in ``frame_E``."""
    frame_E = plant.world_frame() if frame_E is None else frame_E
    return np.array(
        [
            plant.GetFrameByName(name, model_instance).CalcPose(plant_context, frame_E).translation()
            for name in SCHUNK_KEYPOINT_FRAMES
        ]
    )


def _as_actuated(q_actuated: Sequence[float]) -> np.ndarray:
    q = np.asarray(q_actuated, dtype=float)
    if q.shape != (len(SCHUNK_ACTUATED_JOINTS),):
        raise ValueError(f"expected the 9 actuated SVH joint angles {SCHUNK_ACTUATED_JOINTS}; got shape {q.shape}")
    return q


class SchunkKinematics:
    """Forward kinematics of the SVH alone (base_link welded to the world), for posture work.

    ``keypoints(q_actuated)`` returns the (21, 3) keypoints in the base_link frame for the
    9 actuated joint angles (driver order; the couplings are applied exactly). No ports:
    a plain helper around its own finalized MultibodyPlant (``plant``, ``model_instance``,
    ``context``)
    and its SceneGraph (``scene_graph``, for the hand's shapes).
    """

    def __init__(self) -> None:
        plant, self.scene_graph = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.002)
        plant.set_discrete_contact_approximation(DiscreteContactApproximation.kLagged)
        self.model_instance = add_schunk_hand(plant)
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(SCHUNK_BASE_LINK, self.model_instance))
        plant.Finalize()
        self.plant = plant
        self.context = plant.CreateDefaultContext()

    def keypoints(self, q_actuated: Sequence[float]) -> np.ndarray:
        set_schunk_posture(self.plant, self.context, self.model_instance, q_actuated)
        return schunk_keypoints(self.plant, self.context, self.model_instance)
