"""TargetMarker: draws the target pose as a green, translucent, collision-free marker in Meshcat."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Cylinder, Meshcat, Rgba, Shape, Sphere
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

TARGET_GREEN = Rgba(0.1, 0.85, 0.2, 0.35)


class TargetMarker(LeafSystem):
    """Shows ``shape`` (the handed object's shape) at the pose on its input, in green.

    Input ``X_WT`` (abstract RigidTransform). It draws only to Meshcat (no geometry in
    SceneGraph, so it never collides and no camera sees it), at ``publish_period``
    and on forced publishes, into the recording too when Meshcat is recording. The
    object's axis (+z of T) is drawn as a thin green rod.
    """

    def __init__(self, meshcat: Meshcat, shape: Shape | None = None, path: str = "/target",
                 publish_period: float = 0.05):
        super().__init__()
        self._meshcat = meshcat
        self._path = path
        self.DeclareAbstractInputPort("X_WT", _abstract_rigid_transform())
        meshcat.SetObject(f"{path}/object", shape if shape is not None else Sphere(0.02), TARGET_GREEN)
        meshcat.SetObject(f"{path}/axis", Cylinder(0.002, 0.16), Rgba(0.0, 0.6, 0.1, 0.8))
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._draw)
        self.DeclareForcedPublishEvent(self._draw)
        self.DeclareInitializationPublishEvent(self._draw)

    def _draw(self, context) -> None:
        X_WT = self.get_input_port().Eval(context)
        if not np.all(np.isfinite(X_WT.GetAsMatrix4())):
            return
        time = context.get_time()
        self._meshcat.SetTransform(self._path, X_WT, time_in_recording=time)


def _abstract_rigid_transform():
    from pydrake.common.value import AbstractValue

    return AbstractValue.Make(RigidTransform())


__all__ = ["TARGET_GREEN", "TargetMarker"]
