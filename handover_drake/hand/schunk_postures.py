"""The receiver's grasp postures on the Schunk SVH: one template per topology, plus habits.

For each topology code (``handover_drake.grasp.TOPOLOGIES``) there are two 9-vectors of
actuated joint angles (driver order, ``SCHUNK_ACTUATED_JOINTS``):

- WAITING_POSTURES[code]: the open hand a receiver presents before the object arrives,
  shaped as the topology. The topology's object, placed at the target pose that the
  keypoints give (``handover_drake.grasp.pose_estimation.estimate_object_pose``), does not touch the hand, and the thumb tip
  and the contact finger (the topology's contact keypoint nearest the thumb tip) each keep at least
  1 cm from its surface.
- CLOSED_POSTURES[code]: the same topology closed 0.3 rad past the first contact of each
  finger with the object (fingers that never reach it close fully), so that PD position
  control squeezes the object.

Shapes: wc fingers curved around a ball, thumb opposed; wh moderate, even flexion for a
wide cylinder; wp fingers wrapped around a thin bar; rc fingers spread on a rim, thumb
opposed; rp thumb opposes the index/middle tips, ring and little tucked; wt fingers
flexed, thumb at the radial side of the index PIP (lateral pinch).

Object frame convention (models/sdf/objects/*.sdf): the link ``object`` has its frame at
the object's centre and +z along its principal axis (cylinder/bar/pen axis; the symmetry
axis of ball and disk; the card's long side, its thin direction being +y). The target
pose follows the object pose estimator: origin p_m = (p_t + p_c) / 2, z along
p_e - p_s, x the palm normal (wrist, index MCP, little MCP) made orthogonal to z. The
card is thin along y so that this pose puts its faces against the thumb pad and the
radial side of the index, as in a lateral pinch.

Habits: a GraspHabit (a person's constant offsets and per-trial noise) varies the
templates; ``sample_posture(code, rng, habit)`` draws one trial.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handover_drake.hand.schunk import (
    SCHUNK_ACTUATED_JOINTS,
    SCHUNK_LOWER,
    SCHUNK_UPPER,
)
from handover_drake.hand.topologies import TOPOLOGIES, get_topology

# Driver order: Thumb_Flexion, Thumb_Opposition, Index_Finger_Distal, Index_Finger_Proximal,
# Middle_Finger_Distal, Middle_Finger_Proximal, Ring_Finger, Pinky, Finger_Spread.
WAITING_POSTURES: dict[str, np.ndarray] = {
    "wc": np.array([0.05, 0.90, 0.37, 0.15, 0.45, 0.32, 0.42, 0.49, 0.23]),
    "wh": np.array([0.00, 0.89, 0.30, 0.28, 0.32, 0.47, 0.38, 0.39, 0.02]),
    "wp": np.array([0.06, 0.81, 0.61, 0.21, 0.60, 0.25, 0.44, 0.47, 0.01]),
    "rc": np.array([0.10, 0.90, 0.31, 0.43, 0.29, 0.45, 0.35, 0.35, 0.50]),
    "rp": np.array([0.27, 0.70, 0.25, 0.47, 0.30, 0.49, 0.98, 0.90, 0.03]),
    "wt": np.array([0.16, 0.50, 1.20, 0.50, 1.17, 0.68, 0.87, 0.90, 0.30]),
}
CLOSED_POSTURES: dict[str, np.ndarray] = {
    "wc": np.array([0.47, 0.90, 0.95, 0.64, 1.04, 0.78, 0.98, 0.98, 0.23]),
    "wh": np.array([0.42, 0.89, 0.94, 0.75, 0.87, 0.79, 0.78, 0.98, 0.02]),
    "wp": np.array([0.57, 0.98, 1.27, 0.79, 1.26, 0.79, 0.89, 0.98, 0.01]),
    "rc": np.array([0.68, 0.90, 0.97, 0.79, 1.33, 0.79, 0.98, 0.98, 0.50]),
    "rp": np.array([0.50, 0.70, 0.80, 0.79, 0.87, 0.79, 0.98, 0.98, 0.03]),
    "wt": np.array([0.56, 0.50, 1.33, 0.79, 1.33, 0.79, 0.98, 0.98, 0.30]),
}

_FLEXION = np.array([name not in ("Thumb_Opposition", "Finger_Spread") for name in SCHUNK_ACTUATED_JOINTS])
_OPPOSITION = SCHUNK_ACTUATED_JOINTS.index("Thumb_Opposition")
_SPREAD = SCHUNK_ACTUATED_JOINTS.index("Finger_Spread")


@dataclass(frozen=True)
class GraspHabit:
    """One person's way of shaping a grasp: constant offsets (rad) plus per-trial noise.

    ``flexion_bias`` is added to every flexion joint, ``spread`` to Finger_Spread,
    ``thumb_opposition`` to Thumb_Opposition, identically in the waiting and the closed
    posture; ``noise_std`` is the std of the independent per-joint, per-trial noise.
    """

    flexion_bias: float = 0.0
    spread: float = 0.0
    thumb_opposition: float = 0.0
    noise_std: float = 0.0

    @classmethod
    def sample(cls, rng: np.random.Generator) -> "GraspHabit":
        """A random person: offsets ~ N(0, 0.06 rad), noise std ~ U(0.01, 0.04) rad."""
        return cls(
            flexion_bias=float(rng.normal(0.0, 0.06)),
            spread=float(rng.normal(0.0, 0.06)),
            thumb_opposition=float(rng.normal(0.0, 0.06)),
            noise_std=float(rng.uniform(0.01, 0.04)),
        )

    def offsets(self) -> np.ndarray:
        """The habit's constant 9-vector of offsets (driver order)."""
        offset = np.where(_FLEXION, self.flexion_bias, 0.0)
        offset[_OPPOSITION] = self.thumb_opposition
        offset[_SPREAD] = self.spread
        return offset


def template_postures(topology: str) -> tuple[np.ndarray, np.ndarray]:
    """Copies of the (waiting, closed) templates of ``topology``; ValueError if unknown."""
    code = get_topology(topology).code
    return WAITING_POSTURES[code].copy(), CLOSED_POSTURES[code].copy()


def sample_posture(
    topology: str, rng: np.random.Generator, habit: GraspHabit | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """One trial's (waiting_q, closed_q), each 9 joint angles within the joint limits.

    ``habit`` None draws a new person from ``rng``. The same trial noise moves both
    postures, so the closing motion keeps the template's shape.
    """
    waiting, closed = template_postures(topology)
    if habit is None:
        habit = GraspHabit.sample(rng)
    shift = habit.offsets() + rng.normal(0.0, habit.noise_std, len(SCHUNK_ACTUATED_JOINTS))
    return (
        np.clip(waiting + shift, SCHUNK_LOWER, SCHUNK_UPPER),
        np.clip(closed + shift, SCHUNK_LOWER, SCHUNK_UPPER),
    )


__all__ = [
    "CLOSED_POSTURES",
    "GraspHabit",
    "TOPOLOGIES",
    "WAITING_POSTURES",
    "sample_posture",
    "template_postures",
]
