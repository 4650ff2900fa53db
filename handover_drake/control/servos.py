"""Scripted controllers on the 7-D observation: the straight-line servo (the evaluation's
baseline) and the corridor servo (the expert that PPO's warm start clones).

Both return a 6-D action in [-1, 1] (``control.twist_command``). The straight-line servo
goes straight at the target, and cuts through the receiver's fingers in about half of the
trials. The corridor servo knows one thing more than the observation: the object's
approach direction u in the target frame (``grasp.target_refinement.approach_direction``).
On the corridor (within ``radius`` of the line through the target along u, and ahead of
the target by at most ``back`` + ``radius``) it servos straight at the target; anywhere
else to the pre-approach point P = ``back`` u with the target's orientation. Gains, the
pre-approach distance and the corridor's radius are fitted constants (``tuning``).
"""

from __future__ import annotations

import numpy as np

from handover_drake.control.twist_command import TwistScales
from handover_drake.grasp.target_refinement import approach_direction
from handover_drake.hand.topologies import get_topology
from handover_drake.tuning import CORRIDOR_RADIUS, PRE_APPROACH_DISTANCE, SERVO_GAIN


class StraightLineServo:
    """``act(observation) -> action``: ``clip(-gain * [p_TO / s_p, r_TO / s_r], -1, 1)`` with
    the twist's scales, i.e. full speed along the straight line to the target, then
    proportional (``gain`` suits the arm's lag: it covers half the way to its command per step)."""

    name = "straight-line servo"

    def __init__(self, scales: TwistScales = TwistScales(), gain: float = SERVO_GAIN):
        self._scale = np.r_[[scales.translation] * 3, [scales.rotation] * 3]
        self._gain = gain

    def act(self, observation) -> np.ndarray:
        observation = np.asarray(observation, dtype=float)
        return np.clip(-self._gain * observation[:6] / self._scale, -1.0, 1.0)


class CorridorServo:
    """``act(observation, topology)`` -> the 6-D action in [-1, 1]: the straight-line
    servo (``gain``) toward the current goal (``goal``) instead of the target."""

    name = "corridor servo"

    def __init__(self, scales: TwistScales = TwistScales(), back: float = PRE_APPROACH_DISTANCE,
                 radius: float = CORRIDOR_RADIUS, gain: float = SERVO_GAIN):
        if back <= 0 or radius <= 0 or gain <= 0:
            raise ValueError(f"corridor servo needs back, radius and gain > 0, got {back}, {radius}, {gain}")
        self._servo = StraightLineServo(scales, gain)
        self.back, self.radius = float(back), float(radius)

    def goal(self, p_TO: np.ndarray, topology: str) -> np.ndarray:
        """Where the object is sent from ``p_TO`` (in T): the target or the pre-approach point."""
        u = approach_direction(get_topology(topology).object_name)
        along = float(p_TO @ u)
        on_corridor = (0.0 <= along <= self.back + self.radius
                       and np.linalg.norm(p_TO - along * u) <= self.radius)
        return np.zeros(3) if on_corridor else self.back * u

    def act(self, observation, topology: str) -> np.ndarray:
        observation = np.asarray(observation, dtype=float)
        return self._servo.act(np.r_[observation[:3] - self.goal(observation[:3], topology), observation[3:6]])
