"""Retargeting a human right hand's 21 keypoints to the Schunk SVH's 9 actuated joints.

``retarget_to_schunk(keypoints_right, topology=None)`` poses the SVH like the given hand:

1. **Align.** The hand is scaled by its finger length (the mean over index..little of the
   bone lengths MCP -> PIP -> DIP -> tip) and rotated and translated onto the SVH in
   ``base_link`` by a least-squares rigid fit of the palm points (wrist and the four finger
   MCPs, which do not move on the SVH); then (``ALIGNMENT_ROUNDS``) the rotation is fitted
   again, to the 20 bone directions of the SVH posed (steps 2-3, no pull) like the hand, so
   that an error in the five palm points does not turn every finger (synthetic hands with
   8 mm keypoint noise: fingertip residual median 17 -> 13 mm).
2. **Scale each finger to the SVH's (the target).** Each finger and the thumb is rebuilt
   from the SVH's own base keypoint (finger MCP, thumb CMC; fixed on the SVH): every bone
   keeps the aligned hand's direction and gets the length of the SVH's bone (constant on
   the SVH). The target's shape is the hand's (its bone directions), its size the SVH's; the
   wrist and the bases are the SVH's own. ``residual_per_keypoint_m`` is measured against
   this target, so it is what the SVH's 9 coupled joints cannot reproduce of the hand's
   posture, not the difference between a human hand's and the SVH's proportions (the
   residual against the uniformly scaled hand, ``target_uniform``, is reported beside it).
3. **Inverse kinematics.** Drake's ``InverseKinematics`` on the SVH's own plant (base
   welded; the 10 coupled joints held by the plant's coupler constraints through
   ``AddMultibodyPlantConstraints``, every joint within its limits) minimises a weighted
   sum of squared keypoint position errors to the target (the 16 keypoints off the palm
   and the thumb's base) and of ``1 - cos(angle)`` between each of the 15 finger and thumb
   bones and the target's; with ``topology`` (the grasp the hand is recognised as) plus a
   quadratic cost ``prior_weight * |q - WAITING_POSTURES[topology]|^2`` on the 9 actuated
   joints. Every waiting posture template is an initial guess; the lowest cost wins (SNOPT
   where pydrake has it, else another solver ``Solve`` picks).
4. **As the recognised grasp** (``retarget_to_schunk_as``): the SVH's coupled joints cannot
   copy every human finger pose, and a close copy can read as another grasp to the grasp
   classifier (on synthetic hands one in four does; on real photos about half, their thumb
   less opposed than any waiting template's, their fingers between the waiting and the
   closed template, as hands closed on their objects are). No single pull does both: on
   synthetic hands the posed SVH reads as the hand's grasp in >= 90 % only from
   ``prior_weight`` 300, at 17 mm fingertip residual (5 mm without the pull). So the pull
   is raised along ``PRIOR_LADDER`` (0 first) until a caller's check (e.g. the classifier)
   accepts the posed hand: each hand gets the least pull that makes it the recognised grasp.
   ``max_deviation`` optionally also bounds every joint's distance from the waiting posture
   (closer to the postures the handover was tuned and trained on, further from the hand).

The position and direction weights, ``ALIGNMENT_ROUNDS`` and ``TEMPLATE_PRIOR_WEIGHT`` (in ``tuning``) were
chosen on synthetic human hands (``grasp.training.synthesis``, seed ``TUNING_SEED`` of
``benchmarks/photo_retarget.py``, not its scoring seed, with 2 and 8 mm keypoint noise;
``--choose-prior`` prints the prior's sweep) and the SVH's own keypoints, never on real
photos; ``PRIOR_LADDER`` is a geometric ladder from no pull to one that gives the waiting
posture itself, fitted to nothing. One ``retarget_to_schunk`` takes 0.05-0.2 s on a loaded
2-core CPU (two IK problems of six SNOPT starts each), the first another 0.3 s to build the
plant; ``retarget_to_schunk_as`` one more IK problem per rung of the ladder it climbs (up
to 1 s).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from itertools import pairwise

import numpy as np
from pydrake.multibody.inverse_kinematics import (
    AddMultibodyPlantConstraints,
    InverseKinematics,
)
from pydrake.solvers import Solve

from handover_drake.hand.keypoints import (
    BONES,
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
from handover_drake.hand.topologies import get_topology
from handover_drake.tuning import (
    ALIGNMENT_ROUNDS,
    FINGER_DIRECTION_WEIGHT,
    FINGER_POSITION_WEIGHT,
    TEMPLATE_PRIOR_WEIGHT,
    THUMB_DIRECTION_WEIGHT,
    THUMB_POSITION_WEIGHT,
)

# The pulls ``retarget_to_schunk_as`` tries in turn.
PRIOR_LADDER: tuple[float, ...] = (0.0, *(2.0**k for k in range(15)))  # 0, 1, 2, 4, ..., 16384

PALM_POINTS: tuple[int, ...] = (WRIST, *(KEYPOINT_INDEX[f"{f}_mcp"] for f in ("index", "middle", "ring", "little")))
_LONG_FINGERS: tuple[tuple[int, ...], ...] = tuple(FINGER_CHAINS[f] for f in FINGER_NAMES if f != "thumb")
_BASES: tuple[int, ...] = (WRIST, *(chain[0] for chain in FINGER_CHAINS.values()))
_POSITION_POINTS: tuple[int, ...] = tuple(k for k in range(NUM_KEYPOINTS) if k not in _BASES)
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
    ``SCHUNK_LOWER``/``SCHUNK_UPPER``; ``keypoints`` (21, 3): the SVH's keypoints at ``q``;
    ``target`` (21, 3): the hand aligned and each finger scaled to the SVH's (module
    docstring); ``target_uniform`` (21, 3): the hand aligned and scaled as a whole, all in
    ``base_link`` (m); ``residual_per_keypoint_m`` (21,): distances of ``keypoints`` to
    ``target``; ``fingertip_residual_m`` (5,): those of the tips, thumb..little;
    ``fingertip_residual_uniform_m`` (5,): the tips' distances to ``target_uniform``;
    ``scale``: SVH finger length / hand finger length; ``topology`` and ``prior_weight``: the
    waiting posture the prior pulled towards and how hard (None and 0: no prior); ``cost``:
    the optimum's cost; ``success``: whether the solver reported success; ``accepted``:
    ``retarget_to_schunk_as``'s ``accept`` of this result (None where none was made).
    """

    q: np.ndarray
    keypoints: np.ndarray
    target: np.ndarray
    target_uniform: np.ndarray
    residual_per_keypoint_m: np.ndarray
    fingertip_residual_m: np.ndarray
    fingertip_residual_uniform_m: np.ndarray
    scale: float
    topology: str | None
    prior_weight: float
    cost: float
    success: bool
    accepted: bool | None = None


def retarget_to_schunk(keypoints_right, topology: str | None = None, prior_weight: float = TEMPLATE_PRIOR_WEIGHT,
                       max_deviation: float | None = None, fingertips_only: bool = False) -> RetargetResult:
    """The SVH posture whose keypoints best match ``keypoints_right`` (21, 3), metres, any frame.

    ``keypoints_right`` is a right hand in the ``KEYPOINT_NAMES`` order (mirror a left
    hand first). ``topology``: the code of the grasp the hand is recognised as, or None;
    with a code the posture is pulled towards that topology's waiting posture with
    ``prior_weight`` (per rad^2; 0 switches the pull off), and with ``max_deviation`` (rad)
    every actuated joint is kept within that of the waiting posture (a box constraint).
    ``fingertips_only``: the cost is the five fingertips' squared position errors alone (no
    other keypoints, no bone directions), in the alignment too: the SVH's closest copy of the
    fingertips, a bound on the fingertip residual that no weighting does better than (up to
    the solver's local optima). ValueError for any other shape, NaN or inf, a degenerate hand (zero finger length, or
    palm points nearly on one line), an unknown topology, a negative weight or deviation, or
    a deviation without a topology.
    """
    if topology is not None:
        topology = get_topology(topology).code
    if not prior_weight >= 0.0:
        raise ValueError(f"prior_weight must be >= 0, got {prior_weight}")
    _check_deviation(topology, max_deviation)
    return _retargeter().retarget(_validated(keypoints_right), topology, float(prior_weight), max_deviation,
                                  fingertips_only=fingertips_only)


def _check_deviation(topology: str | None, max_deviation: float | None) -> None:
    if max_deviation is not None and (topology is None or not max_deviation >= 0.0):
        raise ValueError(f"max_deviation must be >= 0 and comes with a topology, got {max_deviation} for {topology}")


def retarget_to_schunk_as(keypoints_right, topology: str, accept: Callable[[RetargetResult], bool],
                          prior_weights: Sequence[float] = PRIOR_LADDER,
                          max_deviation: float | None = None) -> RetargetResult:
    """The SVH posed like ``keypoints_right`` with the least pull towards ``topology``'s waiting
    posture that makes ``accept(the posed SVH's RetargetResult)`` true: ``retarget_to_schunk`` with
    each of ``prior_weights`` in turn (increasing), the first accepted result (``accepted`` True),
    or the last weight's if none is (``accepted`` False). E.g. ``accept`` is "the grasp classifier
    reads the posed SVH's keypoints as ``topology``", so that the receiver presents the grasp the
    hand was recognised as, as close to the hand as that allows. ``max_deviation``: as for
    ``retarget_to_schunk``."""
    keypoints = _validated(keypoints_right)
    topology = get_topology(topology).code
    _check_deviation(topology, max_deviation)
    if len(prior_weights) == 0:
        raise ValueError("prior_weights is empty")
    for weight in prior_weights:
        if not weight >= 0.0:
            raise ValueError(f"prior weights must be >= 0, got {weight}")
    aligned = _retargeter().align(keypoints)
    for weight in prior_weights:
        result = _retargeter().retarget(keypoints, topology, float(weight), max_deviation, aligned)
        if accept(result):
            return replace(result, accepted=True)
    return replace(result, accepted=False)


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


def _unit_bones(keypoints: np.ndarray) -> np.ndarray:
    """Unit vectors (20, 3) of the hand's bones (``BONES``: wrist to each finger's base, then along it)."""
    vectors = np.array([keypoints[child] - keypoints[parent] for parent, child in BONES])
    return vectors / np.maximum(np.linalg.norm(vectors, axis=1, keepdims=True), 1e-12)


def _rotation_fit(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The proper rotation R minimising sum |R source_i - target_i|^2 (Kabsch, no translation)."""
    u, _, vt = np.linalg.svd(target.T @ source)
    return u @ np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))]) @ vt


def scale_fingers_to(aligned: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``aligned`` (21, 3) with the wrist and each finger's base at ``reference``'s (21, 3) and
    every finger bone ``aligned``'s direction with ``reference``'s length (a zero-length bone
    takes ``reference``'s direction)."""
    out = reference.copy()
    for chain in FINGER_CHAINS.values():
        for parent, child in pairwise(chain):
            bone = reference[child] - reference[parent]
            direction = aligned[child] - aligned[parent]
            if np.linalg.norm(direction) <= 1e-9:
                direction = bone
            out[child] = out[parent] + np.linalg.norm(bone) * direction / np.linalg.norm(direction)
    return out


class _Retargeter:
    """The SVH's plant and the fixed parts of the problem, built once."""

    def __init__(self) -> None:
        self.kinematics = SchunkKinematics()
        plant = self.kinematics.plant
        self.plant = plant
        self.base = plant.GetFrameByName(SCHUNK_BASE_LINK, self.kinematics.model_instance)
        self.frames = [plant.GetFrameByName(name, self.kinematics.model_instance) for name in SCHUNK_KEYPOINT_FRAMES]
        # The SVH's bone lengths and its wrist, MCPs and thumb CMC do not depend on the posture.
        self.rest = self.kinematics.keypoints(np.zeros(len(SCHUNK_ACTUATED_JOINTS)))
        self.palm = self.rest[list(PALM_POINTS)]
        self.length = _finger_length(self.rest)
        joints = [plant.GetJointByName(name, self.kinematics.model_instance) for name in SCHUNK_ACTUATED_JOINTS]
        self.actuated_index = np.array([joint.position_start() for joint in joints])
        self.starts = [self._full_positions(q) for q in WAITING_POSTURES.values()]

    def _full_positions(self, q_actuated: np.ndarray) -> np.ndarray:
        context = self.plant.CreateDefaultContext()
        set_schunk_posture(self.plant, context, self.kinematics.model_instance, q_actuated)
        return self.plant.GetPositions(context)

    def align(self, keypoints: np.ndarray, fingertips_only: bool = False) -> tuple[float, np.ndarray, np.ndarray]:
        """(scale, the uniformly scaled hand on the SVH's palm, the per-finger scaled target), both
        (21, 3) in ``base_link``: the palm points' rigid fit, then ``ALIGNMENT_ROUNDS`` times the
        rotation re-fitted to the bones of the SVH posed (without a pull) to the last target."""
        scale = self.length / _finger_length(keypoints)
        scaled = scale * keypoints
        R, t = _rigid_fit(scaled[list(PALM_POINTS)], self.palm)
        for _ in range(ALIGNMENT_ROUNDS):
            q_full, _, _ = self._solve(scale_fingers_to(scaled @ R.T + t, self.rest), None, 0.0,
                                       fingertips_only=fingertips_only)
            posed = self.kinematics.keypoints(np.clip(q_full[self.actuated_index], SCHUNK_LOWER, SCHUNK_UPPER))
            R = _rotation_fit(_unit_bones(scaled), _unit_bones(posed))
            t = self.palm.mean(axis=0) - R @ scaled[list(PALM_POINTS)].mean(axis=0)
        uniform = scaled @ R.T + t
        return float(scale), uniform, scale_fingers_to(uniform, self.rest)

    def retarget(self, keypoints: np.ndarray, topology: str | None, prior_weight: float,
                 max_deviation: float | None = None,
                 aligned: tuple[float, np.ndarray, np.ndarray] | None = None,
                 fingertips_only: bool = False) -> RetargetResult:
        scale, uniform, target = aligned or self.align(keypoints, fingertips_only)
        prior = None if topology is None or prior_weight == 0.0 else WAITING_POSTURES[topology]
        box = None if max_deviation is None else (
            np.maximum(WAITING_POSTURES[topology] - max_deviation, SCHUNK_LOWER),
            np.minimum(WAITING_POSTURES[topology] + max_deviation, SCHUNK_UPPER))
        q_full, cost, success = self._solve(target, prior, prior_weight, box, fingertips_only)
        q = np.clip(q_full[self.actuated_index], SCHUNK_LOWER, SCHUNK_UPPER)
        posed = self.kinematics.keypoints(q)
        residual = np.linalg.norm(posed - target, axis=1)
        return RetargetResult(q=q, keypoints=posed, target=target, target_uniform=uniform,
                              residual_per_keypoint_m=residual, fingertip_residual_m=residual[_TIPS],
                              fingertip_residual_uniform_m=np.linalg.norm(posed[_TIPS] - uniform[_TIPS], axis=1),
                              scale=scale, topology=topology if prior is not None else None,
                              prior_weight=prior_weight if prior is not None else 0.0, cost=cost, success=success)

    def _solve(self, target: np.ndarray, prior: np.ndarray | None, prior_weight: float,
               box: tuple[np.ndarray, np.ndarray] | None = None,
               fingertips_only: bool = False) -> tuple[np.ndarray, float, bool]:
        """The plant's positions (19,) of the lowest cost over the starts, the cost, the solver's success."""
        ik = InverseKinematics(self.plant, with_joint_limits=True)
        prog = ik.get_mutable_prog()
        AddMultibodyPlantConstraints(self.plant, ik.q(), prog, ik.context())
        for k in _TIPS if fingertips_only else _POSITION_POINTS:
            weight = FINGER_POSITION_WEIGHT if fingertips_only else _POSITION_WEIGHTS[k]
            ik.AddPositionCost(self.base, target[k], self.frames[k], np.zeros(3), weight * np.eye(3))
        for parent, child in () if fingertips_only else _FINGER_BONES:
            weight = THUMB_DIRECTION_WEIGHT if child in FINGER_CHAINS["thumb"] else FINGER_DIRECTION_WEIGHT
            ik.AddAngleBetweenVectorsCost(self.base, target[child] - target[parent], self.frames[parent],
                                          np.array([1.0, 0.0, 0.0]), weight)
        actuated = ik.q()[self.actuated_index]
        if prior is not None:
            prog.AddQuadraticErrorCost(prior_weight * np.eye(len(actuated)), prior, actuated)
        starts = self.starts
        if box is not None:
            prog.AddBoundingBoxConstraint(box[0], box[1], actuated)
            starts = [self._full_positions(np.clip(q, *box)) for q in WAITING_POSTURES.values()]
        best = min((Solve(ik.prog(), start) for start in starts), key=lambda result: result.get_optimal_cost())
        return best.GetSolution(ik.q()), float(best.get_optimal_cost()), bool(best.is_success())


@lru_cache(maxsize=1)
def _retargeter() -> _Retargeter:
    return _Retargeter()
