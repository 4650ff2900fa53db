"""How the AR10 holds each object: the object's pose X_GO in the AR10 ``grasp`` frame.

The station's weld constraint keeps the object at X_GO while it is held (it models
the AR10's grasp: the AR10 and the held object do not collide). The AR10 presents
the object with its fingers open (``AR10_PRESENT_POSTURE``), 4 cm beyond the
``grasp`` frame along the palm normal, so that no part of the robot comes near the
receiver's waiting fingers.

The holds and the card's presenting wrist are fitted constants (``tuning``).
"""

from __future__ import annotations

from pydrake.math import RigidTransform, RollPitchYaw

from handover_drake.station.robots import AR10_OPEN, SAWYER_NAMED_POSES
from handover_drake.tuning import CARD_PRESENT_J5_J6, HOLD_OFFSET_GO, HOLD_RPY_GO

AR10_PRESENT_POSTURE = AR10_OPEN
_CARD_PRESENT = (*SAWYER_NAMED_POSES["neutral"][:5], *CARD_PRESENT_J5_J6)


def presenting_joints(object_name: str) -> tuple[float, ...]:
    """The Sawyer's 7 start joints (before the episode's noise) for ``object_name``."""
    object_hold_pose(object_name)
    return _CARD_PRESENT if object_name == "card" else tuple(SAWYER_NAMED_POSES["neutral"])


def object_hold_pose(object_name: str) -> RigidTransform:
    """X_GO of ``object_name``; ValueError naming the known objects otherwise."""
    try:
        rpy = HOLD_RPY_GO[object_name]
    except KeyError:
        raise ValueError(f"no AR10 hold defined for object {object_name!r}; known: {sorted(HOLD_RPY_GO)}") from None
    return RigidTransform(RollPitchYaw(rpy), HOLD_OFFSET_GO)
