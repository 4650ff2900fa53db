"""The closing and the hold: the paper's physical success check, one step for every trial.

``close_and_hold`` closes the receiver's hand to its closed posture for ``TrialTiming.close``
s (whatever drives the arm keeps driving it), switches off the weld that models the AR10's
grasp and simulates ``TrialTiming.hold`` s: the object is held when it moved at most
``HOLD_DRIFT_LIMIT`` in the hand's frame after the release. A simulation that fails in it
(Drake raising, e.g. on a NaN pose) drops the object: ``Hold(False, NaN)``. The evaluation's env
(``rl.envs.dynamic.DynamicHandover.close_and_hold``), the learned handover
(``trials.policy_handover``) and the scripted one (``trials.scripted_handover``) all run it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

HOLD_DRIFT_LIMIT = 0.02  # m: how far the object may move in the closed hand and still count as held


@dataclass
class TrialTiming:
    """Durations of a trial's phases, in simulated seconds: the scripted ``approach`` and
    ``settle``, the ``close`` and the ``hold`` of every trial. The approach takes 2 s: the
    card's way into the lateral pinch (wt) is narrow, and a slower 3 s approach, which
    differential IK tracks along another joint path, grazed the thumb."""

    approach: float = 2.0
    settle: float = 0.5
    close: float = 0.8
    hold: float = 1.0

    def recording_opening(self) -> float:
        """Seconds before a recorded trial's end at which its recording opens: a moment
        (0.3 s) before the receiver's hand closes."""
        return self.close + self.hold + 0.3


@dataclass(frozen=True)
class Hold:
    """What the closing check measured: ``held`` (``drift`` <= ``HOLD_DRIFT_LIMIT``) and
    ``drift``, how far (m) the object moved in the hand's frame after the release (NaN
    where the simulation failed)."""

    held: bool
    drift: float


def close_and_hold(simulator, station, station_context, closed_posture, timing: TrialTiming) -> Hold:
    """Runs the closing check (module docstring) on ``simulator``, whose Diagram holds
    ``station`` (a ``station.builder.HandoverStation``; its context ``station_context``)."""
    plant = station.plant()
    plant_context = station.GetSubsystemContext(plant, station_context)
    station.GetInputPort("receiver.position").FixValue(station_context, np.asarray(closed_posture, dtype=float))
    try:
        simulator.AdvanceTo(simulator.get_context().get_time() + timing.close)
        station.set_object_held(station_context, False)
        X_HandO_release = _object_in_hand(plant, plant_context, station.handles)
        simulator.AdvanceTo(simulator.get_context().get_time() + timing.hold)
    except RuntimeError:  # the simulation failed: the object counts as dropped
        return Hold(False, float("nan"))
    X_HandO_end = _object_in_hand(plant, plant_context, station.handles)
    drift = float(np.linalg.norm(X_HandO_end.translation() - X_HandO_release.translation()))
    return Hold(drift <= HOLD_DRIFT_LIMIT, drift)


def _object_in_hand(plant, plant_context, handles) -> RigidTransform:
    X_WHand = plant.GetFrameByName("base_link", handles.receiver).CalcPoseInWorld(plant_context)
    return X_WHand.inverse() @ plant.EvalBodyPoseInWorld(plant_context, handles.object_body)
