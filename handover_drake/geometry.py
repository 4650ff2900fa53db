"""The pose error between the object O and the target T, as the paper's eq. 2 uses it."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix

POSITION_TOLERANCE = 0.015  # m, docs/topologies.md (success thresholds)
ORIENTATION_TOLERANCE = 0.1  # rad per axis, docs/topologies.md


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


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The cross products (..., 3) of the vectors ``a`` and ``b`` (..., 3): ``np.cross``'s own
    products and differences, component by component (the same bits), without its axis
    handling, which is most of the cost on a few vectors."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def rotation_from_vector(rotation_vector: np.ndarray) -> RotationMatrix:
    """The rotation of the rotation vector (axis * angle, rad); identity below 1e-12 rad."""
    x, y, z = rotation_vector.tolist()
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return RotationMatrix()
    s = math.sin(0.5 * angle) / angle
    return RotationMatrix(Quaternion(math.cos(0.5 * angle), s * x, s * y, s * z))


def rotation_about(axis: np.ndarray, angle: float) -> RotationMatrix:
    """The rotation by ``angle`` (rad) about the unit vector ``axis``: RotationMatrix(AngleAxis(angle,
    axis)) through its quaternion, which pydrake turns into a RotationMatrix in 2/3 of the time."""
    x, y, z = axis.tolist()
    s = math.sin(0.5 * angle)
    return RotationMatrix(Quaternion(math.cos(0.5 * angle), s * x, s * y, s * z))


def within_tolerances(distance: float, orientation_error, position_tolerance: float = POSITION_TOLERANCE,
                      orientation_tolerance: float = ORIENTATION_TOLERANCE) -> bool:
    """The success criterion (docs/topologies.md) on the pose error (``pose_error``'s output)."""
    return bool(distance <= position_tolerance and (np.abs(orientation_error) <= orientation_tolerance).all())
