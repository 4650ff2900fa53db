"""A receiver moving on a ``hand.receiver_motion.ReceiverPath`` in one station's context.

``MovingReceiver.place(time, X_WO)`` sets the station's ``receiver_mount`` frame (a context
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
the estimate is carried with the hand like the first one), taken among its poses equal up to the
held object's symmetry (``grasp.object_symmetry.equivalent_poses``: a card's half turns, a
cylinder's end for end) in the one that puts the robot's hand (its ``right_hand`` frame,
``HandoverPlant.X_HO``) farthest from the receiver's hand (its mount's origin): the new grasp
takes the object, not the robot's fingers holding it. With ``way_in`` (m; 0: straight in) the
target is first the new one moved that far back along the clearest way in
(``station.receiver_target.way_in_offset``, once per trial, with the new target's orientation): the
held object backs off and turns out there, away from the hand, and the new target is the
target from the first call whose object pose ``X_WO`` lies within ``WAY_IN_REACHED`` of it
(looser than the success tolerances: an object within those of the backed-off target
always goes on to the new one). ``X_WT_seat``: the new grasp's target itself. ``restore``
puts the mount back at the waiting pose.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from pydrake.math import RigidTransform

from handover_drake.geometry import relative_pose, vector_length, within_tolerances
from handover_drake.grasp.object_symmetry import equivalent_poses
from handover_drake.hand.receiver_motion import ReceiverPath
from handover_drake.station.receiver_target import opened_posture, receiver_target, way_in_offset

# (m, rad per axis): the backed-off target counts as reached within these (the twist's translation
# slows within 3 cm of its target, control.twist_command); looser than geometry's success tolerances
WAY_IN_REACHED = (0.03, 0.2)


class MovingReceiver:
    """``path`` in ``station`` (its ``station_context`` and the plant's ``plant_context`` in
    it) with the waiting hand's target
    ``X_WT_wait`` from ``target_source``; ``regrasp`` (topology, waiting posture, closed
    posture; needed where the path changes the grasp) and the first ``waiting_posture``;
    ``set_posture(q)`` poses or commands the receiver's joints. ``closed_posture``: the
    closed posture of the grasp now (None: the episode's); ``regrasp_posture``: the waiting
    posture the hand re-shapes to, opened for the held object (None: the path keeps its grasp);
    ``way_in``: how far back (m) the held object goes before the new grasp's target (module
    docstring; 0: straight in)."""

    def __init__(self, station, station_context, plant_context, path: ReceiverPath, X_WT_wait: RigidTransform,
                 target_source: str, waiting_posture, set_posture: Callable[[np.ndarray], None],
                 regrasp: tuple | None = None, way_in: float = 0.0):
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
        self.regrasp_posture = self._way_in = None
        if self._regrasp is not None:
            topology, waiting, closed = self._regrasp
            object_name = station.scenario.object_name
            self.regrasp_posture = opened_posture(station, station_context, topology, waiting, closed, target_source,
                                                  object_name)
            if way_in > 0:
                self._way_in = way_in_offset(station, station_context, topology, self.regrasp_posture,
                                             target_source, object_name, way_in)
        self.closed_posture = None
        self.X_WT_seat = None

    def velocity(self, time: float) -> np.ndarray:
        """The target's translational velocity at ``time`` (3, m/s, world): the hand's."""
        return self.path.velocity(time)

    def place(self, time: float, X_WO: RigidTransform) -> RigidTransform:
        """The receiver at the path's pose of ``time`` (module docstring), the held object at
        ``X_WO``; returns X_WT."""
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
        X_WT = X_Displacement @ self._X_WT_wait
        if self.closed_posture is None:
            return X_WT
        X_OH, p_WHand = self._station.handles.X_HO.inverse(), X_WHand.translation()
        X_WT = max(equivalent_poses(X_WT, self._station.scenario.object_name),
                   key=lambda X: vector_length((X @ X_OH).translation() - p_WHand))
        self.X_WT_seat = X_WT
        if self._way_in is not None:
            X_WT_back = RigidTransform(X_WT.rotation(), X_WT.translation() + self._way_in)
            p_TO, orientation_error = relative_pose(X_WO, X_WT_back)
            if not within_tolerances(vector_length(p_TO), orientation_error, *WAY_IN_REACHED):
                return X_WT_back
            self._way_in = None
        return X_WT

    def restore(self) -> None:
        """The mount back at the waiting pose."""
        self._mount.SetPoseInParentFrame(self._plant_context, self._X_WWait)
