"""How the AR10 holds each object: the object's pose X_GO in the AR10 ``grasp`` frame.

The station's weld constraint keeps the object at X_GO while it is held (it models
the AR10's grasp: the AR10 and the held object do not collide). The AR10 presents
the object with its fingers open (``AR10_PRESENT_POSTURE``), 4 cm beyond the
``grasp`` frame along the palm normal, so that no part of the robot comes near the
receiver's waiting fingers.

The rotations were chosen by a search over the 24 axis-aligned rotations, two AR10
postures (open, holding) and three offsets (0, 2, 4 cm): for each topology's
template posture, inverse kinematics put the object at the target of paper eq. 1 and at
the pre-approach pose (10 cm back along the target's x), and the choice with the
largest signed distance between the receiver's hand and the robot won (all >= 4 cm).
"""

from __future__ import annotations

import math

import numpy as np

from pydrake.math import RigidTransform, RollPitchYaw

from handover_drake.robots import AR10_OPEN, SAWYER_NAMED_POSES

AR10_PRESENT_POSTURE = AR10_OPEN
_OFFSET = (0.0, 0.04, 0.0)
_HALF_PI = math.pi / 2

# Object name -> rpy of the object frame O in the AR10 grasp frame G [rad].
_HOLD_RPY: dict[str, tuple[float, float, float]] = {
    "ball": (math.pi, 0.0, -_HALF_PI),
    "large_cylinder": (-_HALF_PI, 0.0, -_HALF_PI),
    "handle_bar": (-_HALF_PI, 0.0, -_HALF_PI),
    "disk": (math.pi, 0.0, -_HALF_PI),
    "pen": (-_HALF_PI, 0.0, -_HALF_PI),
    "card": (0.0, _HALF_PI, 0.0),
}


# The side the object comes in from (unit direction in the target frame T; +x is the
# receiver's palm normal). Straight in along the palm normal, except for the card: a
# lateral pinch leaves room only between the thumb pad and the radial side of the index,
# and the card slides into it along (-1, -1, -1) in T. Chosen by measurement among the 26
# axis and diagonal directions: the object's clearance to the hand along the straight
# way in (>= 7 mm over 20 posture variants), then the scripted servo through the
# pre-approach point (no contact in 20 variants) and the demo's closing (held).
_APPROACH_FROM_T: dict[str, tuple[float, float, float]] = {"card": (-1.0, -1.0, -1.0)}


# The Sawyer joints the robot presents each object from before the approach: "neutral",
# except for the card, whose hold turns the wrist (j5 -1.6, j6 2.3 instead of 0.57, 3.32):
# from neutral, the card's target orientation lies beyond the wrist's range along the
# local (differential IK) path, and j4/j6 stopped at their limits in 8 of 20 posture
# variants. Chosen on a grid of j5 x j6 by the scripted servo through the pre-approach
# point: 20 of 20 handed over from 0.43 m away on average.
_CARD_PRESENT = (*SAWYER_NAMED_POSES["neutral"][:5], -1.6, 2.3)


def presenting_joints(object_name: str) -> tuple[float, ...]:
    """The Sawyer's 7 start joints (before the episode's noise) for ``object_name``."""
    object_hold_pose(object_name)
    return _CARD_PRESENT if object_name == "card" else tuple(SAWYER_NAMED_POSES["neutral"])


def approach_direction(object_name: str) -> np.ndarray:
    """The unit direction (3,) in T the object approaches its target from."""
    object_hold_pose(object_name)
    direction = np.asarray(_APPROACH_FROM_T.get(object_name, (1.0, 0.0, 0.0)), dtype=float)
    return direction / np.linalg.norm(direction)


def object_hold_pose(object_name: str) -> RigidTransform:
    """X_GO of ``object_name``; ValueError naming the known objects otherwise."""
    try:
        rpy = _HOLD_RPY[object_name]
    except KeyError:
        raise ValueError(f"no AR10 hold defined for object {object_name!r}; known: {sorted(_HOLD_RPY)}") from None
    return RigidTransform(RollPitchYaw(rpy), _OFFSET)
