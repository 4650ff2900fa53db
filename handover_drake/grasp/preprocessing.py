"""Input preprocessing for the grasp classifier: keypoints (N, 21, 3) -> features (N, 63).

Three named variants (``PREPROCESSINGS``):

- ``"raw"``: the 63 world-frame coordinates as they come (the paper's input; ablation).
- ``"palm_frame"``: wrist-centred, rotated into the palm frame P, divided by the palm
  size (mean wrist -> index/middle/ring/little MCP distance). Removes the wrist pose
  and the hand size.
- ``"canonical"`` (default): ``"palm_frame"``, then every bone keeps its direction but
  gets the length of the reference hand's bone (palm size 1), rebuilt from the wrist
  outwards. Removes each person's (or robot hand's) proportions too, so only the joint
  configuration is left; this is what carries the classifier across to the receiver's robot hand.

Palm frame P (right-hand convention): origin at the wrist; +z the palm normal
n = normalise((p_indexMCP - p_wrist) x (p_littleMCP - p_wrist)), which for a right hand
points out of the palm (palmar side); +y the direction from the wrist to the midpoint of
the index and little MCPs, made orthogonal to z (distal); +x = y x z (radial, towards the
thumb). A left hand must be mirrored (x -> -x) before, or its palm normal points dorsal.

The MLP then standardises the 63 features with the training set's mean and sd (fixed
buffers of ``GraspMLP``).
"""

from __future__ import annotations

import numpy as np

from handover_drake.geometry import cross
from handover_drake.grasp.validation import validate_keypoints
from handover_drake.hand import human_hand
from handover_drake.hand.keypoints import BONES, KEYPOINT_INDEX, WRIST

PREPROCESSINGS: tuple[str, ...] = ("raw", "palm_frame", "canonical")
DEFAULT_PREPROCESSING = "canonical"

_INDEX_MCP = KEYPOINT_INDEX["index_mcp"]
_LITTLE_MCP = KEYPOINT_INDEX["little_mcp"]
_MCPS = [KEYPOINT_INDEX[f"{f}_mcp"] for f in ("index", "middle", "ring", "little")]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def palm_normal(keypoints: np.ndarray) -> np.ndarray:
    """Unit palm normal(s) (..., 3) of keypoints (..., 21, 3): out of the palm of a right hand."""
    wrist = keypoints[..., WRIST, :]
    return _unit(cross(keypoints[..., _INDEX_MCP, :] - wrist, keypoints[..., _LITTLE_MCP, :] - wrist))


def palm_frame(keypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R_WP (..., 3, 3) (columns x, y, z of P in W) and p_WP (..., 3) of keypoints (..., 21, 3)."""
    wrist = keypoints[..., WRIST, :]
    z = palm_normal(keypoints)
    forward = 0.5 * (keypoints[..., _INDEX_MCP, :] + keypoints[..., _LITTLE_MCP, :]) - wrist
    y = _unit(forward - np.sum(forward * z, axis=-1, keepdims=True) * z)
    x = cross(y, z)
    return np.stack([x, y, z], axis=-1), wrist


def palm_size(keypoints: np.ndarray) -> np.ndarray:
    """Mean wrist -> finger-MCP distance (...,) in the keypoints' unit."""
    return np.linalg.norm(keypoints[..., _MCPS, :] - keypoints[..., WRIST:WRIST + 1, :], axis=-1).mean(axis=-1)


def to_palm_frame(keypoints: np.ndarray) -> np.ndarray:
    """Keypoints (N, 21, 3) expressed in P and divided by the palm size."""
    R_WP, p_WP = palm_frame(keypoints)
    p_P = np.einsum("nji,nkj->nki", R_WP, keypoints - p_WP[:, None, :])
    return p_P / palm_size(keypoints)[:, None, None]


def _reference_bone_lengths() -> np.ndarray:
    lengths, bases = human_hand.reference_shape(1)
    flat = human_hand.hand_keypoints(lengths, bases, np.zeros((1, 4, 4)),
                                     np.array([[45.0, 0, 0, 0, 0]]), np.array([[8, 12]]))[0]
    bone = np.array([np.linalg.norm(flat[c] - flat[p]) for p, c in BONES])
    return bone / palm_size(flat)


REFERENCE_BONE_LENGTHS: np.ndarray = _reference_bone_lengths()


BONE_PARENTS = np.array([parent for parent, _ in BONES])
BONE_CHILDREN = np.array([child for _, child in BONES])
# BONES runs wrist -> base -> ... -> tip per finger, children 1..20 in order: a cumulative
# sum of the bone vectors along each finger rebuilds its chain.
assert np.array_equal(BONE_CHILDREN, np.arange(1, 21))


def to_canonical_skeleton(keypoints_P: np.ndarray) -> np.ndarray:
    """Palm-frame keypoints (N, 21, 3) rebuilt with the reference hand's bone lengths."""
    bones = _unit(keypoints_P[:, BONE_CHILDREN] - keypoints_P[:, BONE_PARENTS]) * REFERENCE_BONE_LENGTHS[:, None]
    out = np.zeros_like(keypoints_P)
    out[:, 1:] = np.cumsum(bones.reshape(-1, 5, 4, 3), axis=2).reshape(-1, 20, 3)
    return out


def preprocess(keypoints, name: str = DEFAULT_PREPROCESSING) -> np.ndarray:
    """Features (N, 63) of keypoints (21, 3) or (N, 21, 3) under preprocessing ``name``."""
    if name not in PREPROCESSINGS:
        raise ValueError(f"unknown preprocessing {name!r}; expected one of {PREPROCESSINGS}")
    array = validate_keypoints(keypoints)
    if array.ndim == 2:
        array = array[None]
    if name == "palm_frame":
        array = to_palm_frame(array)
    elif name == "canonical":
        array = to_canonical_skeleton(to_palm_frame(array))
    return array.reshape(array.shape[0], -1).astype(np.float32)
