"""One scripted handover in the dynamic station: approach, close the receiver's hand, release, hold.

This is the physical success check of the paper: the robot brings the
object to a target pose in the receiver's waiting hand, the human (Schunk) hand
closes, the weld that models the AR10's grasp is switched off, and the object must
stay in the hand for ``hold_time`` seconds. Contacts between the robot or the object
and the human hand are counted while the robot approaches.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.trajectories import PiecewisePose

from handover_drake.geometry import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    pose_error,
    within_tolerances,
)
from handover_drake.grasp.target_refinement import approach_direction
from handover_drake.station.builder import HandoverStation, schunk_waiting_positions
from handover_drake.station.object_holds import AR10_PRESENT_POSTURE
from handover_drake.station.pose_trajectory_source import PoseTrajectorySource
from handover_drake.station.receiver_target import receiver_target
from handover_drake.trials.outcome import Status, classify
from handover_drake.tuning import PRE_APPROACH_DISTANCE

HOLD_DRIFT_LIMIT = 0.02  # m: how far the object may move in the closed hand and still count as held


@dataclass
class HandoverOutcome:
    """What one handover trial measured (lengths in metres, angles in radians)."""

    topology: str
    reached: bool
    position_error: float
    orientation_error: tuple[float, float, float]
    max_contacts_before_closing: int
    held: bool
    hold_drift: float
    status: Status

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class TrialTiming:
    """Durations of the trial's phases, in simulated seconds. The approach takes 2 s: the
    card's way into the lateral pinch (wt) is narrow, and a slower 3 s approach, which
    differential IK tracks along another joint path, grazed the thumb."""

    approach: float = 2.0
    settle: float = 0.5
    close: float = 0.8
    hold: float = 1.0


def approach_trajectory(X_WO_start: RigidTransform, X_WT: RigidTransform, duration: float,
                        approach_from_T=(1.0, 0.0, 0.0)) -> PiecewisePose:
    """Start -> pre-approach (``tuning.PRE_APPROACH_DISTANCE`` from the target along the unit
    direction ``approach_from_T``, in T) -> target, as a PiecewisePose."""
    direction_T = np.asarray(approach_from_T, dtype=float) / np.linalg.norm(approach_from_T)
    X_WPre = RigidTransform(X_WT.rotation(), X_WT @ (PRE_APPROACH_DISTANCE * direction_T))
    times = [0.0, 0.6 * duration, duration]
    return PiecewisePose.MakeLinear(times, [X_WO_start, X_WPre, X_WT])


def run_scripted_handover(station: HandoverStation, closed_posture: np.ndarray,
                          timing: TrialTiming | None = None, meshcat=None,
                          position_tolerance: float = POSITION_TOLERANCE,
                          orientation_tolerance: float = ORIENTATION_TOLERANCE,
                          X_WT: RigidTransform | None = None,
                          approach_from_T=None, observer=None) -> HandoverOutcome:
    """Runs one scripted handover in ``station`` (a new Diagram wraps it) and returns its outcome.

    ``X_WT`` defaults to the target estimated from the receiver's keypoints as the
    scenario's topology (``station.receiver_target``'s "keypoints"), ``approach_from_T``
    (the unit direction in T the object comes from) to its object's
    (``grasp.target_refinement.approach_direction``). With ``meshcat`` the run is recorded there (the caller publishes it);
    ``observer(station_context, final)`` sees the station's context every 0.05 s of the
    approach (final False) and at the end (True).
    """
    timing = timing or TrialTiming()
    handles = station.handles
    plant = station.plant()
    scenario = station.scenario

    probe_context = station.CreateDefaultContext()
    if X_WT is None:
        X_WT = receiver_target(station, probe_context, scenario.topology, "keypoints")
    if approach_from_T is None:
        approach_from_T = approach_direction(scenario.object_name)
    X_WO_start = plant.EvalBodyPoseInWorld(plant.GetMyContextFromRoot(probe_context), handles.object_body)

    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station)
    source = builder.AddNamedSystem("approach", PoseTrajectorySource(
        approach_trajectory(X_WO_start, X_WT, timing.approach, approach_from_T)))
    builder.Connect(source.get_output_port(), station.GetInputPort("sawyer.X_WO_desired"))
    diagram = builder.Build()

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station_context = station.GetMyMutableContextFromRoot(context)
    station.GetInputPort("ar10.position").FixValue(station_context, AR10_PRESENT_POSTURE)
    schunk_port = station.GetInputPort("schunk.position")
    schunk_port.FixValue(station_context, schunk_waiting_positions(scenario))
    plant_context = plant.GetMyMutableContextFromRoot(context)

    simulator.Initialize()
    if meshcat is not None:
        meshcat.StartRecording(set_visualizations_while_recording=False)
    max_contacts = 0
    steps = max(int(round((timing.approach + timing.settle) / 0.05)), 1)
    for k in range(1, steps + 1):
        simulator.AdvanceTo(k * (timing.approach + timing.settle) / steps)
        if observer is not None:
            observer(station_context, False)
        contacts = station.receiver_contacts(station_context)
        max_contacts = max(max_contacts, contacts)

    X_WO = plant.EvalBodyPoseInWorld(plant_context, handles.object_body)
    distance, rotation_error = pose_error(X_WO, X_WT)
    reached = within_tolerances(distance, rotation_error, position_tolerance, orientation_tolerance)

    held, drift = close_and_hold(simulator, station, station_context, closed_posture, timing)
    if observer is not None:
        observer(station_context, True)
    if meshcat is not None:
        meshcat.StopRecording()

    status = classify(within_tolerances=reached, touched=max_contacts > 0, ended=True, held=held)
    return HandoverOutcome(scenario.topology, reached, float(distance),
                           tuple(float(e) for e in rotation_error), int(max_contacts), held, drift, status)


def close_and_hold(simulator, station: HandoverStation, station_context, closed_posture,
                   timing: TrialTiming) -> tuple[bool, float]:
    """The physical check: the receiver's hand closes to ``closed_posture`` for
    ``timing.close`` s (whatever drives the arm keeps driving it), the grasp weld is
    released and ``timing.hold`` s are simulated. Returns (held, drift): how far (m) the
    object moved in the hand's frame after the release; held when drift <= HOLD_DRIFT_LIMIT."""
    plant = station.plant()
    plant_context = station.GetSubsystemContext(plant, station_context)
    station.GetInputPort("schunk.position").FixValue(station_context, np.asarray(closed_posture, dtype=float))
    simulator.AdvanceTo(simulator.get_context().get_time() + timing.close)
    station.set_object_held(station_context, False)
    X_HandO_release = _object_in_hand(plant, plant_context, station.handles)
    simulator.AdvanceTo(simulator.get_context().get_time() + timing.hold)
    X_HandO_end = _object_in_hand(plant, plant_context, station.handles)
    drift = float(np.linalg.norm(X_HandO_end.translation() - X_HandO_release.translation()))
    return drift <= HOLD_DRIFT_LIMIT, drift


def _object_in_hand(plant, plant_context, handles) -> RigidTransform:
    X_WHand = plant.GetFrameByName("base_link", handles.schunk).CalcPoseInWorld(plant_context)
    return X_WHand.inverse() @ plant.EvalBodyPoseInWorld(plant_context, handles.object_body)
