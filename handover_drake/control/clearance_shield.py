"""A clearance shield: the desired object pose may close in on the receiver's hand only
by a fraction of the clearance per control step (a discrete-time control barrier function).

The robot's hand (AR10) and the object move rigidly with the held frame. For each pair of
a robot/object geometry and a receiver hand's geometry nearer than ``horizon``, with
signed distance phi, witness point c on the robot's side and unit normal n (the direction
in which moving c increases phi), a motion of the desired pose by a translation dp of the
object's origin and a small rotation theta (world frame, about that origin) changes phi
by about n . (dp + theta x r), r = c - p_WO. The shield keeps

    n . (dp + theta x r) >= -rate * max(phi - margin, 0)    for every such pair,

so that the clearance shrinks at most by the share ``rate`` of what is left above
``margin`` per step, and a pair already within the margin may not come nearer. A moving
receiver's hand moves by dh over the step, which changes phi by -n . dh: with ``hand_motion``
the condition's right side gains n . dh, so the object gives way to a hand coming at it, and
the pairs are looked for |dh| farther (``query_horizon``). The arm covers only a share of the
way to its desired pose per step (``tuning.KINEMATIC_ARM_RESPONSE``, the dynamic arm's step
response), so dh is the hand's motion over the step divided by that share
(``hand_motion_over_step``); chosen on validation trials (docs/results/receiver_motion.md). Of the
motions that satisfy every pair it takes the one nearest the commanded (dp_0, theta_0):
min |dp - dp_0|^2 + (rotation_length |theta - theta_0|)^2, a quadratic program of 6
variables solved by Drake's ``Solve``. For a still hand standing still always satisfies the
conditions (the object may sit within the margin of fingers on opposite sides, where pushing
out of both is impossible); should the solver fail (a moving hand closing in from opposite
sides), the desired pose stays at the measured one.
With no pair within ``horizon`` (everywhere but the last centimetres) the command is unchanged.

Why: the policies' touches of the receiver's hand come within 15 mm of the target, a
finger a few millimetres beside the object's path (docs/RESULTS.md); the shield lets the
object slide along that finger instead of into it, and stops where the target itself
leaves no room (a timeout rather than a touch). The Sawyer's links are not rigid with the
held frame and stay out of it (they never came near the hand in the evaluations).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import QueryObject
from pydrake.math import RigidTransform
from pydrake.solvers import MathematicalProgram, Solve

from handover_drake.geometry import rotation_from_vector


@dataclass(frozen=True)
class ClearanceShield:
    """``margin`` (m): the clearance the shield keeps; ``rate`` in (0, 1]: the share of the
    clearance above the margin a step may take; ``horizon`` (m): pairs farther apart are
    ignored; ``rotation_length`` (m): the length that weighs rotation against translation
    in the nearest-motion cost (module docstring)."""

    margin: float = 0.001
    rate: float = 0.5
    horizon: float = 0.02
    rotation_length: float = 0.05

    def query_horizon(self, hand_motion: np.ndarray) -> float:
        """How far (m) to look for pairs when the receiver's hand moves by ``hand_motion`` (3, m)
        over the step: ``horizon`` and that far again, so that a fast hand is seen before it arrives."""
        return self.horizon + float(np.linalg.norm(hand_motion))

    def __post_init__(self):
        if not (0 <= self.margin < self.horizon and 0 < self.rate <= 1 and self.rotation_length > 0):
            raise ValueError(f"clearance shield needs 0 <= margin < horizon, rate in (0, 1] and a positive "
                             f"rotation_length, got {self}")


def hand_motion_over_step(v_WHand: np.ndarray, period: float, response: float) -> np.ndarray:
    """The hand's motion (3, m) that a step's desired pose gives way to, for a hand moving at
    ``v_WHand`` (3, m/s) over ``period`` s with an arm that covers the share ``response`` of the
    way to its desired pose per step: v period / response, so that the object, not only its
    desired pose, keeps ahead of the hand."""
    return np.asarray(v_WHand, dtype=float) * (period / response)


@dataclass(frozen=True)
class ClosePair:
    """One pair of the shield's query: ``distance`` (m, signed), ``witness`` (3, world: the
    point on the robot's side), ``normal`` (3, world, unit: moving ``witness`` along it
    increases the distance)."""

    distance: float
    witness: np.ndarray
    normal: np.ndarray


def close_pairs(query_object: QueryObject, human: set, robot: set, horizon: float) -> list[ClosePair]:
    """The pairs of a ``robot`` and a ``human`` geometry (GeometryId sets) nearer than
    ``horizon`` (m), from SceneGraph's signed-distance query."""
    pairs = []
    for pair in query_object.ComputeSignedDistancePairwiseClosestPoints(horizon):
        if pair.id_A in robot and pair.id_B in human:
            point, robot_id, normal = pair.p_ACa, pair.id_A, pair.nhat_BA_W
        elif pair.id_B in robot and pair.id_A in human:
            point, robot_id, normal = pair.p_BCb, pair.id_B, -pair.nhat_BA_W
        else:
            continue
        pairs.append(ClosePair(pair.distance, query_object.GetPoseInWorld(robot_id) @ point, normal))
    return pairs


def shielded_pose(X_WO: RigidTransform, X_WD: RigidTransform, pairs: list[ClosePair],
                  shield: ClearanceShield, hand_motion: np.ndarray | None = None) -> RigidTransform:
    """The desired pose nearest ``X_WD`` whose motion from the measured ``X_WO`` keeps every
    pair's clearance condition (module docstring); ``X_WD`` itself when it does. ``hand_motion``
    (3, world, m; None: a still hand): how far the receiver's hand moves over the step, which
    each pair's condition adds (n . hand_motion): the object gives way to a hand coming at it."""
    if not pairs:
        return X_WD
    p_WO, R_WO = X_WO.translation(), X_WO.rotation()
    R_OD = (X_WD.rotation() @ R_WO.inverse()).ToAngleAxis()  # the rotation in world, about p_WO
    commanded = np.concatenate([X_WD.translation() - p_WO, R_OD.axis() * R_OD.angle()])
    A = np.array([np.concatenate([pair.normal, np.cross(pair.witness - p_WO, pair.normal)]) for pair in pairs])
    lower = np.array([-shield.rate * max(pair.distance - shield.margin, 0.0) for pair in pairs])
    if hand_motion is not None:
        lower = lower + np.array([pair.normal for pair in pairs]) @ np.asarray(hand_motion, dtype=float)
    if (A @ commanded >= lower).all():
        return X_WD
    program = MathematicalProgram()
    motion = program.NewContinuousVariables(6, "motion")
    weights = np.diag([1.0] * 3 + [shield.rotation_length ** 2] * 3)
    program.AddQuadraticErrorCost(weights, commanded, motion)
    program.AddLinearConstraint(A, lower, np.full(len(pairs), np.inf), motion)
    result = Solve(program)
    if not result.is_success():
        return X_WO
    dp, theta = np.split(result.GetSolution(motion), 2)
    return RigidTransform(rotation_from_vector(theta) @ R_WO, p_WO + dp)
