"""Rotations of many frames at once, as numpy arrays: the batched counterparts of the
``RotationMatrix`` operations the kinematic env uses (``geometry``, ``twist_command``).

A batch of rotations is an (N, 3, 3) array, of vectors an (N, 3) array. The formulas are
Drake's: ``rotation_vector`` goes through ``RotationMatrix.ToQuaternion`` (the trace
branches, w >= 0) and Eigen's ``AngleAxis`` of a quaternion (angle in [0, pi], axis (1, 0, 0)
at zero angle); ``matrix_of_quaternion`` is ``RotationMatrix(Quaternion)``, scaled by
2 / |q|^2. The results agree with Drake's to rounding (tests/test_batched_env.py).
"""

from __future__ import annotations

import numpy as np


def quaternion_of_matrix(R: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions (w, x, y, z), w >= 0, of the rotations ``R`` (N, 3, 3)."""
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    trace = m00 + m11 + m22
    d21, d02, d10 = R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]
    s01, s02, s12 = R[:, 0, 1] + R[:, 1, 0], R[:, 0, 2] + R[:, 2, 0], R[:, 1, 2] + R[:, 2, 1]
    q = np.empty((len(R), 4))
    first = (trace >= m00) & (trace >= m11) & (trace >= m22)
    second = ~first & (m00 >= m11) & (m00 >= m22)
    third = ~first & ~second & (m11 >= m22)
    fourth = ~(first | second | third)
    for rows, columns in ((first, (1.0 + trace, d21, d02, d10)),
                          (second, (d21, 1.0 - (trace - 2 * m00), s01, s02)),
                          (third, (d02, s01, 1.0 - (trace - 2 * m11), s12)),
                          (fourth, (d10, s02, s12, 1.0 - (trace - 2 * m22)))):
        if rows.any():  # most rotations take the first branch
            for k, column in enumerate(columns):
                q[rows, k] = column[rows]
    q /= np.sqrt(np.einsum("ij,ij->i", q, q))[:, None]
    q[q[:, 0] < 0] *= -1.0
    return q


def angle_axis(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(angles (N,) in [0, pi], unit axes (N, 3)) of the rotations ``R`` (N, 3, 3)."""
    q = quaternion_of_matrix(R)
    norm = np.sqrt(np.einsum("ij,ij->i", q[:, 1:], q[:, 1:]))
    angle = 2.0 * np.arctan2(norm, np.abs(q[:, 0]))
    axis = np.zeros((len(R), 3))
    axis[:, 0] = 1.0
    nonzero = norm != 0
    axis[nonzero] = q[nonzero, 1:] / norm[nonzero, None]
    return angle, axis


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """(N, 3) rotation vectors (axis * angle) of the rotations ``R`` (N, 3, 3)."""
    angle, axis = angle_axis(R)
    return axis * angle[:, None]


def matrix_of_quaternion(q: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices of the (N, 4) quaternions (w, x, y, z), any nonzero norm."""
    w, x, y, z = q.T
    scale = 2.0 / np.einsum("ij,ij->i", q, q)
    sx, sy, sz = scale * x, scale * y, scale * z
    swx, swy, swz = sx * w, sy * w, sz * w
    sxx, sxy, sxz = sx * x, sy * x, sz * x
    syy, syz, szz = sy * y, sz * y, sz * z
    R = np.empty((len(q), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = 1.0 - syy - szz, sxy - swz, sxz + swy
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sxy + swz, 1.0 - sxx - szz, syz - swx
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = sxz - swy, syz + swx, 1.0 - sxx - syy
    return R


def rotation_about(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations by ``angle`` (N,) about the unit ``axis`` (N, 3), as
    ``geometry.rotation_about``."""
    half = 0.5 * np.asarray(angle, dtype=float)
    return matrix_of_quaternion(np.concatenate([np.cos(half)[:, None], np.sin(half)[:, None] * axis], axis=1))


def rotation_from_vector(v: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations of the rotation vectors ``v`` (N, 3); identity below 1e-12 rad,
    as ``geometry.rotation_from_vector``."""
    angle = np.sqrt(np.einsum("ij,ij->i", v, v))
    small = angle < 1e-12
    safe = np.where(small, 1.0, angle)
    s = np.sin(0.5 * angle) / safe
    q = np.concatenate([np.cos(0.5 * angle)[:, None], s[:, None] * v], axis=1)
    q[small] = (1.0, 0.0, 0.0, 0.0)
    return matrix_of_quaternion(q)
