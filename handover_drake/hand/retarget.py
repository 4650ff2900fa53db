"""Retargeting a human right hand's 21 keypoints to the Schunk SVH's 9 actuated joints.

``retarget_to_schunk(keypoints_right)`` poses the SVH like the given hand:

1. **Scale and align.** The hand is scaled to the SVH's size by its finger length (the
   mean over index..little of the bone lengths MCP -> PIP -> DIP -> tip, which does not
   depend on the posture; the SVH's fingers are short for its palm, and a palm-based scale
   puts the extended fingertips of a hand with longer fingers out of its reach), then rotated
   and translated onto the SVH in ``base_link`` by a least-squares rigid fit of the palm
   points (wrist and the four finger MCPs, which do not move on the SVH).
2. **Inverse kinematics.** Drake's ``InverseKinematics`` on the SVH's own plant (base
   welded; the 10 coupled joints held by the plant's coupler constraints through
   ``AddMultibodyPlantConstraints``, every joint within its limits) minimises a weighted
   sum of squared keypoint position errors over the keypoints off the palm (the thumb CMC
   left out: it sits 4 cm further out on the SVH than on a human hand) and of
   ``1 - cos(angle)`` between each of the 15 finger and thumb bones and the hand's, from
   every waiting posture template (``schunk_postures.WAITING_POSTURES``) as the initial
   guess; the lowest cost wins (SNOPT where pydrake has it, else another solver ``Solve``
   picks).

The scaling and the weights were chosen on synthetic human hands
(``grasp.training.synthesis``) and the SVH's own keypoints, never on real photos. One
call takes 0.1-0.2 s on a loaded 2-core CPU (six SNOPT solves), the first another 0.3 s
to build the plant.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import pairwise

import numpy as np
from pydrake.multibody.inverse_kinematics import (
    AddMultibodyPlantConstraints,
    InverseKinematics,
)
from pydrake.solvers import Solve

from handover_drake.hand.keypoints import (
    FINGER_CHAINS,
    FINGER_NAMES,
    FINGERTIPS,
    KEYPOINT_INDEX,
    NUM_KEYPOINTS,
    WRIST,
)
from handover_drake.hand.schunk import (
    SCHUNK_ACTUATED_JOINTS,
    SCHUNK_BASE_LINK,
    SCHUNK_KEYPOINT_FRAMES,
    SCHUNK_LOWER,
    SCHUNK_UPPER,
    SchunkKinematics,
    set_schunk_posture,
)
from handover_drake.hand.schunk_postures import WAITING_POSTURES

# Cost weights: per square metre of keypoint position error (fingers, thumb), and per unit of
# (1 - cos) of a bone's angle (fingers, thumb).
FINGER_POSITION_WEIGHT: float = 1.0e4
THUMB_POSITION_WEIGHT: float = 3.0e3
FINGER_DIRECTION_WEIGHT: float = 10.0
THUMB_DIRECTION_WEIGHT: float = 10.0

PALM_POINTS: tuple[int, ...] = (WRIST, *(KEYPOINT_INDEX[f"{f}_mcp"] for f in ("index", "middle", "ring", "little")))
_LONG_FINGERS: tuple[tuple[int, ...], ...] = tuple(FINGER_CHAINS[f] for f in FINGER_NAMES if f != "thumb")
_POSITION_POINTS: tuple[int, ...] = tuple(
    k for k in range(NUM_KEYPOINTS) if k not in PALM_POINTS and k != KEYPOINT_INDEX["thumb_cmc"]
)
# Bones along each finger and the thumb (parent, child): on the SVH each runs along the parent frame's +x.
_FINGER_BONES: tuple[tuple[int, int], ...] = tuple(
    pair for chain in FINGER_CHAINS.values() for pair in pairwise(chain)
)
_POSITION_WEIGHTS: np.ndarray = np.array([
    0.0 if k not in _POSITION_POINTS else THUMB_POSITION_WEIGHT if k in FINGER_CHAINS["thumb"]
    else FINGER_POSITION_WEIGHT for k in range(NUM_KEYPOINTS)])
_TIPS: np.ndarray = np.array([FINGERTIPS[f] for f in FINGER_NAMES])


@dataclass(frozen=True)
class RetargetResult:
    """The SVH posed like a hand.

    ``q`` (9,): actuated joint angles, driver order (``SCHUNK_ACTUATED_JOINTS``), within
    ``SCHUNK_LOWER``/``SCHUNK_UPPER``; ``keypoints`` (21, 3): the SVH's keypoints at ``q``
    and ``target`` (21, 3): the hand's keypoints scaled and aligned, both in ``base_link``
    (m); ``residual_per_keypoint_m`` (21,): their distances; ``fingertip_residual_m`` (5,):
    those of the tips, thumb..little; ``scale``: SVH size / hand size; ``cost``: the
    optimum's cost; ``success``: whether the solver reported success.
    """

    q: np.ndarray
    keypoints: np.ndarray
    target: np.ndarray
    residual_per_keypoint_m: np.ndarray
    fingertip_residual_m: np.ndarray
    scale: float
    cost: float
    success: bool


def retarget_to_schunk(keypoints_right) -> RetargetResult:
    """The SVH posture whose keypoints best match ``keypoints_right`` (21, 3), metres, any frame.

    ``keypoints_right`` is a right hand in the ``KEYPOINT_NAMES`` order (mirror a left
    hand first). ValueError for any other shape, NaN or inf, or a degenerate hand (zero
    finger length, or palm points nearly on one line).
    """
    return _retargeter().retarget(_validated(keypoints_right))


def _validated(keypoints) -> np.ndarray:
    array = np.asarray(keypoints, dtype=float)
    if array.shape != (NUM_KEYPOINTS, 3):
        raise ValueError(f"keypoints must have shape ({NUM_KEYPOINTS}, 3), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError("keypoints contain NaN or inf")
    length = _finger_length(array)
    palm = array[list(PALM_POINTS)] - array[list(PALM_POINTS)].mean(axis=0)
    singular = np.linalg.svd(palm, compute_uv=False)
    if length <= 1e-6 or singular[1] <= 0.05 * length:
        raise ValueError(f"degenerate hand: finger length {length:.3g}, palm points' spread {singular[:2]}")
    return array


def _finger_length(keypoints: np.ndarray) -> float:
    """Mean length (MCP -> PIP -> DIP -> tip, along the bones) of the index..little fingers."""
    return float(np.mean([np.linalg.norm(np.diff(keypoints[list(chain)], axis=0), axis=1).sum()
                          for chain in _LONG_FINGERS]))


def _rigid_fit(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, t (a proper rotation) minimising sum |R source_i + t - target_i|^2 (Kabsch)."""
    mu_s, mu_t = source.mean(axis=0), target.mean(axis=0)
    u, _, vt = np.linalg.svd((target - mu_t).T @ (source - mu_s))
    d = np.sign(np.linalg.det(u @ vt))
    R = u @ np.diag([1.0, 1.0, d]) @ vt
    return R, mu_t - R @ mu_s


class _Retargeter:
    """The SVH's plant and the fixed parts of the problem, built once."""

    def __init__(self) -> None:
        self.kinematics = SchunkKinematics()
        plant = self.kinematics.plant
        self.plant = plant
        self.base = plant.GetFrameByName(SCHUNK_BASE_LINK, self.kinematics.model_instance)
        self.frames = [plant.GetFrameByName(name, self.kinematics.model_instance) for name in SCHUNK_KEYPOINT_FRAMES]
        self.palm = self.kinematics.keypoints(np.zeros(len(SCHUNK_ACTUATED_JOINTS)))[list(PALM_POINTS)]
        self.length = _finger_length(self.kinematics.keypoints(np.zeros(len(SCHUNK_ACTUATED_JOINTS))))
        joints = [plant.GetJointByName(name, self.kinematics.model_instance) for name in SCHUNK_ACTUATED_JOINTS]
        self.actuated_index = np.array([joint.position_start() for joint in joints])
        self.starts = [self._full_positions(q) for q in WAITING_POSTURES.values()]

    def _full_positions(self, q_actuated: np.ndarray) -> np.ndarray:
        context = self.plant.CreateDefaultContext()
        set_schunk_posture(self.plant, context, self.kinematics.model_instance, q_actuated)
        return self.plant.GetPositions(context)

    def retarget(self, keypoints: np.ndarray) -> RetargetResult:
        scale = self.length / _finger_length(keypoints)
        scaled = scale * keypoints
        R, t = _rigid_fit(scaled[list(PALM_POINTS)], self.palm)
        target = scaled @ R.T + t
        q_full, cost, success = self._solve(target)
        q = np.clip(q_full[self.actuated_index], SCHUNK_LOWER, SCHUNK_UPPER)
        posed = self.kinematics.keypoints(q)
        residual = np.linalg.norm(posed - target, axis=1)
        return RetargetResult(q=q, keypoints=posed, target=target, residual_per_keypoint_m=residual,
                              fingertip_residual_m=residual[_TIPS], scale=float(scale), cost=cost, success=success)

    def _solve(self, target: np.ndarray) -> tuple[np.ndarray, float, bool]:
        """The plant's positions (19,) of the lowest cost over the starts, the cost, the solver's success."""
        ik = InverseKinematics(self.plant, with_joint_limits=True)
        AddMultibodyPlantConstraints(self.plant, ik.q(), ik.get_mutable_prog(), ik.context())
        for k in _POSITION_POINTS:
            ik.AddPositionCost(self.base, target[k], self.frames[k], np.zeros(3), _POSITION_WEIGHTS[k] * np.eye(3))
        for parent, child in _FINGER_BONES:
            direction = target[child] - target[parent]
            weight = THUMB_DIRECTION_WEIGHT if child in FINGER_CHAINS["thumb"] else FINGER_DIRECTION_WEIGHT
            if np.linalg.norm(direction) > 1e-9:
                ik.AddAngleBetweenVectorsCost(self.base, direction, self.frames[parent], np.array([1.0, 0.0, 0.0]),
                                              weight)
        best = min((Solve(ik.prog(), start) for start in self.starts), key=lambda result: result.get_optimal_cost())
        return best.GetSolution(ik.q()), float(best.get_optimal_cost()), bool(best.is_success())


@lru_cache(maxsize=1)
def _retargeter() -> _Retargeter:
    return _Retargeter()
