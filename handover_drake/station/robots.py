"""Names, named poses and joint-limit checks for the Sawyer arm and the AR10 hand.

The models themselves are ``models/sdf/sawyer.sdf`` (model ``sawyer``) and
``models/sdf/ar10_right.sdf`` (model ``ar10``); their header comments document the
sources and every modelling choice. This module holds the constants other modules
use to address them, so that joint names and poses are written down once.

Frames other modules weld or track:

* sawyer: ``base`` (arm base, welded to the world by the station), ``right_hand``
  (tool flange; +z is the approach direction).
* ar10: ``mount`` (weld it to sawyer ``right_hand``), ``wrist_plate``, ``palm``
  (centre of the palm's front face), ``grasp`` (where a held object's centre sits),
  ``fingertip1`` .. ``fingertip4`` (little, ring, middle, index) and ``thumbtip``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

SAWYER_MODEL = "sawyer"
SAWYER_JOINTS = tuple(f"right_j{i}" for i in range(7))
SAWYER_BASE_FRAME = "base"
SAWYER_FLANGE_FRAME = "right_hand"
SAWYER_NAMED_POSES = {
    # sawyer_description/params/named_poses.yaml, right_j0 .. right_j6. "shipping" is
    # for the bare arm: with the AR10 mounted, the hand touches right_l2/right_l4 there.
    "neutral": (0.00, -1.18, 0.00, 2.18, 0.00, 0.57, 3.3161),
    "shipping": (0.00, -1.57, 0.00, 2.79, 0.00, -2.79, 3.3161),
}

AR10_MODEL = "ar10"
AR10_MOUNT_FRAME = "mount"
AR10_GRASP_FRAME = "grasp"
AR10_ACTUATED_JOINTS = tuple(f"servo{i}" for i in range(10))
# Coupled DIP joints: tipN = AR10_DIP_MULTIPLIER * PIP + AR10_DIP_OFFSET.
AR10_COUPLED_JOINTS = {"tip1": "servo3", "tip2": "servo5", "tip3": "servo7", "tip4": "servo9"}
AR10_DIP_MULTIPLIER = 0.49
AR10_DIP_OFFSET = 0.16
# Order of AR10_ACTUATED_JOINTS: thumb rotation, thumb flexion, then MCP, PIP of
# little, ring, middle and index.
AR10_OPEN = (0.85, 0.34, 0.17, 0.17, 0.17, 0.17, 0.17, 0.17, 0.17, 0.17)
# Fingertips and thumb tip on a 5 cm sphere centred at the ``grasp`` frame.
AR10_HOLD = (1.62, 0.71, 1.00, 1.28, 1.01, 1.01, 1.02, 1.07, 1.22, 1.22)


def _joints(plant: MultibodyPlant, model_instance: ModelInstanceIndex, joint_names: Sequence[str]):
    joints = []
    for name in joint_names:
        if not plant.HasJointNamed(name, model_instance):
            model = plant.GetModelInstanceName(model_instance)
            raise ValueError(f"model {model!r} has no joint named {name!r}")
        joint = plant.GetJointByName(name, model_instance)
        if joint.num_positions() != 1:
            raise ValueError(f"joint {name!r} has {joint.num_positions()} positions; expected 1")
        joints.append(joint)
    return joints


def joint_limits(
    plant: MultibodyPlant, model_instance: ModelInstanceIndex, joint_names: Sequence[str]
) -> tuple[np.ndarray, np.ndarray]:
    """The position limits ``(lower, upper)`` of the named one-dof joints, in that order."""
    joints = _joints(plant, model_instance, joint_names)
    lower = np.array([j.position_lower_limits()[0] for j in joints])
    upper = np.array([j.position_upper_limits()[0] for j in joints])
    return lower, upper


def check_within_limits(
    plant: MultibodyPlant,
    model_instance: ModelInstanceIndex,
    joint_names: Sequence[str],
    q: Sequence[float],
) -> None:
    """Raises ValueError naming the first joint whose value in ``q`` is outside its limits."""
    q = np.asarray(q, dtype=float)
    if q.shape != (len(joint_names),):
        raise ValueError(f"expected {len(joint_names)} joint values, got shape {q.shape}")
    lower, upper = joint_limits(plant, model_instance, joint_names)
    for name, value, lo, hi in zip(joint_names, q, lower, upper):
        if not lo <= value <= hi:
            raise ValueError(f"joint {name!r} = {value:.6g} is outside its limits [{lo:.6g}, {hi:.6g}]")


def ar10_joint_positions(q_actuated: Sequence[float]) -> dict[str, float]:
    """All 14 AR10 joint angles for the 10 actuated ones (AR10_ACTUATED_JOINTS order):
    the actuated values plus the coupled DIP joints tip1..tip4."""
    q_actuated = np.asarray(q_actuated, dtype=float)
    if q_actuated.shape != (len(AR10_ACTUATED_JOINTS),):
        raise ValueError(f"expected {len(AR10_ACTUATED_JOINTS)} AR10 servo values, got shape {q_actuated.shape}")
    positions = dict(zip(AR10_ACTUATED_JOINTS, q_actuated.tolist()))
    for tip, pip in AR10_COUPLED_JOINTS.items():
        positions[tip] = AR10_DIP_MULTIPLIER * positions[pip] + AR10_DIP_OFFSET
    return positions


def set_default_joint_positions(
    plant: MultibodyPlant, model_instance: ModelInstanceIndex, positions: Mapping[str, float]
) -> None:
    """Sets the default angles of the named one-dof joints (before or after Finalize),
    e.g. ``set_default_joint_positions(plant, ar10, ar10_joint_positions(AR10_OPEN))``."""
    names = list(positions)
    for joint, name in zip(_joints(plant, model_instance, names), names):
        joint.set_default_positions([float(positions[name])])
