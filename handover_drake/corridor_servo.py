"""``CorridorServo``: a scripted expert that comes in along the object's approach corridor.

The straight-line servo (``systems.ppo_policy_controller.ScriptedServo``) cuts through
the receiver's fingers in about half of the trials. This expert knows one thing more
than the 7-D observation: the object's approach direction u in the target frame
(``object_holds.approach_direction``). It is stateless, a function of the observation
and u: on the corridor (within ``radius`` of the line through the target along u, and
ahead of the target by at most ``back`` + ``radius``) it servos straight at the target;
anywhere else it servos to the pre-approach point P = ``back`` u with the target's
orientation. Its demonstrations warm-start PPO (``imitation``).

``back`` is 15 cm: from 10 cm the way from the robot's start to the card's pre-approach
point (wt, diagonal) swept the AR10's palm through the receiver's index finger in 16 of the
evaluation's 100 wt receivers (9 to 18 cm from the target, kinematic fidelity; PPO cloned
from it kept the habit: 15 of its 19 wt touches); from 15 cm none, the other topologies
unchanged or better (kinematic, 100 receivers each: wc 100 %, wh 96 -> 97 %, wp 99 %,
rc 100 %, rp 87 %, wt 84 -> 100 %).
"""

from __future__ import annotations

import numpy as np

from handover_drake.grasp.topologies import get_topology
from handover_drake.object_holds import approach_direction
from handover_drake.systems.ppo_policy_controller import ScriptedServo
from handover_drake.systems.twist_command import TwistScales


class CorridorServo:
    """``act(observation, topology)`` -> the 6-D action in [-1, 1]: the straight-line
    servo (``ScriptedServo``, ``gain``) toward the current goal instead of the target."""

    name = "corridor"

    def __init__(self, scales: TwistScales = TwistScales(), back: float = 0.15, radius: float = 0.01,
                 gain: float = 0.5):
        if back <= 0 or radius <= 0 or gain <= 0:
            raise ValueError(f"corridor servo needs back, radius and gain > 0, got {back}, {radius}, {gain}")
        self._servo = ScriptedServo(scales, gain)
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
