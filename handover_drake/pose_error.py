"""The pose error between the object O and the target T, as the paper's eq. 2 uses it."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

POSITION_TOLERANCE = 0.015  # m, DESIGN.md §5
ORIENTATION_TOLERANCE = 0.1  # rad per axis, DESIGN.md §5


def pose_error(X_WO: RigidTransform, X_WT: RigidTransform) -> tuple[float, np.ndarray]:
    """``(d, (h, l, k))``: d = |p_TO|, the distance between the object's and the
    target's origins; (h, l, k) = the rotation vector (axis * angle, radians) of
    R_TO, expressed in T: its x, y, z components are the orientation errors about
    the target's x, y, z axes. The rotation vector is used rather than roll-pitch-yaw
    because it is continuous and its norm is the geodesic angle between the frames.
    """
    p_TO, rotation_vector = relative_pose(X_WO, X_WT)
    return vector_length(p_TO), rotation_vector


def relative_pose(X_WO: RigidTransform, X_WT: RigidTransform) -> tuple[np.ndarray, np.ndarray]:
    """``(p_TO, rotation vector of R_TO)``, both in T: the observation's relative pose."""
    X_TO = X_WT.inverse() @ X_WO
    angle_axis = X_TO.rotation().ToAngleAxis()
    return X_TO.translation(), angle_axis.axis() * angle_axis.angle()


def vector_length(v: np.ndarray) -> float:
    """The Euclidean norm of the float vector ``v``: ``np.linalg.norm``'s own formula for
    it (the same bits), without that function's overhead, which is most of the cost on a
    3-vector."""
    return math.sqrt(v.dot(v))


def rotation_from_vector(rotation_vector: np.ndarray) -> RotationMatrix:
    """The rotation of the rotation vector (axis * angle, rad); identity below 1e-12 rad."""
    angle = vector_length(rotation_vector)
    if angle < 1e-12:
        return RotationMatrix()
    return RotationMatrix(AngleAxis(angle, rotation_vector / angle))


def within_tolerances(distance: float, orientation_error, position_tolerance: float = POSITION_TOLERANCE,
                      orientation_tolerance: float = ORIENTATION_TOLERANCE) -> bool:
    """The success criterion of DESIGN.md §5 on the pose error (``pose_error``'s output)."""
    return bool(distance <= position_tolerance and (np.abs(orientation_error) <= orientation_tolerance).all())
