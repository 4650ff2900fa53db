"""PoseTrajectorySource: a PiecewisePose played back as an abstract RigidTransform output."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem
from pydrake.trajectories import PiecewisePose


class PoseTrajectorySource(LeafSystem):
    """Output ``X_WO`` (abstract RigidTransform): ``trajectory.GetPose(t)``, held at
    the trajectory's end pose after its end time. No inputs."""

    def __init__(self, trajectory: PiecewisePose):
        super().__init__()
        self._trajectory = trajectory
        self.DeclareAbstractOutputPort("X_WO", lambda: AbstractValue.Make(RigidTransform()), self._calc,
                                       prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output) -> None:
        t = min(context.get_time(), self._trajectory.end_time())
        output.set_value(self._trajectory.GetPose(t))
