"""Object pose from a grasp's keypoints (paper §2.2, eq. 1 and the "wt" rule; docs/topologies.md).

Frame T of the object to hand over, all in the keypoints' frame W:

- origin p_m = 0.5 (p_t + p_c): p_t the thumb tip; p_c the one of the topology's
  ``contact`` keypoints closest to p_t (the index..little tips; for "rp" the index and
  middle tips; for "wt" the index PIP);
- +z along p_e - p_s (the topology's ``axis``), normalised: the object's principal axis
  (eq. 1's line l(t) = p_m + t (p_e - p_s));
- +x the palm normal (``preprocessing.palm_normal``: normal of the plane wrist, index MCP,
  little MCP, pointing out of the palm of a right hand) made orthogonal to z; if the
  normal is (nearly) parallel to z, the palm's distal direction (wrist -> middle MCP) is
  used instead;
- +y = z x x.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from handover_drake.geometry import cross
from handover_drake.grasp.preprocessing import palm_normal
from handover_drake.grasp.validation import validate_keypoints
from handover_drake.hand.keypoints import FINGERTIPS, KEYPOINT_INDEX, WRIST
from handover_drake.hand.topologies import Topology, get_topology

_THUMB_TIP = FINGERTIPS["thumb"]


def contact_index(keypoints: np.ndarray, topology_code: str | Topology) -> int:
    """The keypoint index of p_c in one hand (21, 3): the topology's contact keypoint
    nearest the thumb tip."""
    candidates = get_topology(topology_code).contact_indices
    return candidates[int(np.argmin(np.linalg.norm(keypoints[list(candidates)] - keypoints[_THUMB_TIP], axis=1)))]


def contact_point(keypoints: np.ndarray, topology_code: str | Topology) -> np.ndarray:
    """p_c (3,) of one hand (21, 3)."""
    return keypoints[contact_index(keypoints, topology_code)]


def object_position(keypoints, topology_code: str | Topology) -> np.ndarray:
    """p_m (3,) = 0.5 (p_t + p_c) of one hand."""
    return _midpoint(_one_hand(keypoints), topology_code)


def _midpoint(keypoints: np.ndarray, topology_code: str | Topology) -> np.ndarray:
    return 0.5 * (keypoints[_THUMB_TIP] + contact_point(keypoints, topology_code))


def estimate_object_pose(keypoints, topology: str | Topology) -> RigidTransform:
    """X_WT of the object for one hand's keypoints (21, 3) (or a 63-vector), metres, and a topology (code or record)."""
    keypoints = _one_hand(keypoints)
    p_m = _midpoint(keypoints, topology)
    start, end = get_topology(topology).axis_indices
    axis = keypoints[end] - keypoints[start]
    length = np.linalg.norm(axis)
    if length < 1e-9:
        raise ValueError(f"object axis of topology {topology!r} is degenerate (p_s == p_e)")
    z = axis / length
    x = _orthogonal_unit(palm_normal(keypoints), z)
    if x is None:
        x = _orthogonal_unit(keypoints[KEYPOINT_INDEX["middle_mcp"]] - keypoints[WRIST], z)
    if x is None:
        raise ValueError("cannot complete the object frame: palm normal and distal direction are parallel to the axis")
    y = cross(z, x)
    return RigidTransform(RotationMatrix(np.column_stack([x, y, z])), p_m)


def _orthogonal_unit(v: np.ndarray, z: np.ndarray) -> np.ndarray | None:
    v = v - np.dot(v, z) * z
    norm = np.linalg.norm(v)
    return None if not np.isfinite(norm) or norm < 1e-6 else v / norm


def _one_hand(keypoints) -> np.ndarray:
    array = validate_keypoints(keypoints)
    if array.ndim != 2:
        raise ValueError(f"estimate_object_pose takes one hand (21, 3), got {array.shape}")
    return array
