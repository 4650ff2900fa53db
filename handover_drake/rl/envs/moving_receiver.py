"""A receiver moving on a ``hand.receiver_motion.ReceiverPath`` in one station's context.

``MovingReceiver.place(time)`` sets the station's ``receiver_mount`` frame (a context
parameter, ``station.builder.HandoverPlant``) to the path's pose at ``time``, so that the
geometry and the contact queries see the hand where it is, and returns the
target carried with the hand rigidly (the waiting hand's target moved by the hand's
displacement). Where the path changes the grasp, from its second ``grasps`` time the hand
re-shapes to the new topology's waiting posture opened for the object the robot holds
(``station.receiver_target.opened_posture``, once per trial: the new topology's template is
made for its own object, and the held object at its new target keeps ``station.receiver_target.REGRASP_ROOM`` from
the hand as the training's static receivers do; the joints on a minimum-jerk profile over the
path's ``reshape_duration``, ``ReceiverPath.posture_at``, handed to ``set_posture``:
the kinematic fidelity sets the joints, the dynamic one commands them), and the new
topology's target, for the object the robot holds (``station.receiver_target``'s
``object_name``), is estimated again from the hand's keypoints at each call (the ``receiver.keypoints`` port
reads the hand's joints only and puts it at the waiting pose, ``station.receiver_keypoints``:
the estimate is carried with the hand like the first one). ``restore``
puts the mount back at the waiting pose.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from pydrake.math import RigidTransform

from handover_drake.hand.receiver_motion import ReceiverPath
from handover_drake.station.receiver_target import opened_posture, receiver_target


class MovingReceiver:
    """``path`` in ``station`` (its ``station_context`` and the plant's ``plant_context`` in
    it) with the waiting hand's target
    ``X_WT_wait`` from ``target_source``; ``regrasp`` (topology, waiting posture, closed
    posture; needed where the path changes the grasp) and the first ``waiting_posture``;
    ``set_posture(q)`` poses or commands the receiver's joints. ``closed_posture``: the
    closed posture of the grasp now (None: the episode's); ``regrasp_posture``: the waiting
    posture the hand re-shapes to, opened for the held object (None: the path keeps its grasp)."""

    def __init__(self, station, station_context, plant_context, path: ReceiverPath, X_WT_wait: RigidTransform,
                 target_source: str, waiting_posture, set_posture: Callable[[np.ndarray], None],
                 regrasp: tuple | None = None):
        if len(path.grasps) > 1 and regrasp is None:
            raise ValueError("a path that changes the grasp needs the grasp it changes to (regrasp)")
        self.path = path
        self._station, self._station_context, self._plant_context = station, station_context, plant_context
        self._mount = station.handles.receiver_mount
        self._X_WWait = station.scenario.X_WHand.GetDeterministicValue()
        self._X_WT_wait = X_WT_wait
        self._target_source = target_source
        self._waiting = np.asarray(waiting_posture, dtype=float)
        self._set_posture = set_posture
        self._regrasp = regrasp if len(path.grasps) > 1 else None
        self.regrasp_posture = None
        if self._regrasp is not None:
            topology, waiting, closed = self._regrasp
            self.regrasp_posture = opened_posture(station, station_context, topology, waiting, closed, target_source,
                                                  station.scenario.object_name)
        self.closed_posture = None

    def velocity(self, time: float) -> np.ndarray:
        """The target's translational velocity at ``time`` (3, m/s, world): the hand's."""
        return self.path.velocity(time)

    def place(self, time: float) -> RigidTransform:
        """The receiver at the path's pose of ``time`` (module docstring); returns X_WT."""
        X_WHand = self.path.X_WHand(time)
        self._mount.SetPoseInParentFrame(self._plant_context, X_WHand)
        X_Displacement = X_WHand @ self._X_WWait.inverse()
        if self._regrasp is not None and time >= self.path.grasps[1][0]:
            topology, _, closed = self._regrasp
            if self.path.reshape_fraction(time) >= 1.0:
                self._regrasp = None
            self._set_posture(self.path.posture_at(time, self._waiting, self.regrasp_posture))
            self.closed_posture = closed
            self._X_WT_wait = receiver_target(self._station, self._station_context, topology, self._target_source,
                                              self._station.scenario.object_name)
        return X_Displacement @ self._X_WT_wait

    def restore(self) -> None:
        """The mount back at the waiting pose."""
        self._mount.SetPoseInParentFrame(self._plant_context, self._X_WWait)
