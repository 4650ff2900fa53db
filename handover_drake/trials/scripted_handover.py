"""One scripted handover in the dynamic station: approach, close the receiver's hand, release, hold.

The robot brings the object along a straight path to a target pose in the receiver's
waiting hand; then the paper's physical success check (``trials.closing``): the
receiver's hand closes, the weld that models the AR10's grasp is switched off, and the
object must stay in the hand for ``TrialTiming.hold`` seconds. Contacts between the robot
or the object and the human hand are counted while the robot approaches. The outcome is a
``trials.outcome.TrialOutcome``.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.trajectories import PiecewisePose

from handover_drake.geometry import pose_error, within_tolerances
from handover_drake.grasp.target_refinement import approach_direction
from handover_drake.station.builder import HandoverStation, receiver_waiting_positions
from handover_drake.station.object_holds import AR10_PRESENT_POSTURE
from handover_drake.station.pose_trajectory_source import PoseTrajectorySource
from handover_drake.station.receiver_target import receiver_target
from handover_drake.station.scenario import RECORDING_FPS
from handover_drake.trials.closing import TrialTiming, close_and_hold
from handover_drake.trials.outcome import TrialOutcome, classify
from handover_drake.tuning import PRE_APPROACH_DISTANCE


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
                          X_WT: RigidTransform | None = None,
                          approach_from_T=None, observer=None) -> TrialOutcome:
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
    station.GetInputPort("receiver.position").FixValue(station_context, receiver_waiting_positions(scenario))
    plant_context = plant.GetMyMutableContextFromRoot(context)

    simulator.Initialize()
    if meshcat is not None:
        meshcat.StartRecording(frames_per_second=RECORDING_FPS, set_visualizations_while_recording=False)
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
    reached = within_tolerances(distance, rotation_error)
    approach_time = simulator.get_context().get_time()

    hold = close_and_hold(simulator, station, station_context, closed_posture, timing)
    if observer is not None:
        observer(station_context, True)
    if meshcat is not None:
        meshcat.StopRecording()

    status = classify(within_tolerances=reached, touched=max_contacts > 0, ended=True, held=hold.held)
    return TrialOutcome(scenario.topology, status, distance, rotation_error, max_contacts, held=hold.held,
                        hold_drift=hold.drift, sim_time=approach_time)

