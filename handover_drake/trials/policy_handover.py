"""One handover by a policy inside one Drake Diagram: the station sees the receiver's hand,
its own chain estimates the target, the policy brings the object there, the hand closes.

The Diagram: the station (its ``target.X_WT`` from the receiver's keypoints, the grasp
classifier and the object pose estimator; from the camera's pixels in a ``from_pixels``
scenario) closed by ``control.loops.add_policy_loop`` (observation -> PpoPolicyController
-> TwistCommand, behind a clearance shield if given). The policy acts every control step
until the object is within the tolerances and then until it is within the closing gate (at
most ``SETTLE_STEPS`` more), or until ``STEP_LIMIT``; a touch of the receiver's hand ends
the trial, and so does a grasp the station's classifier is uncertain of once it has seen
the hand (``PERCEPTION_STEPS``): no handover, status UNCERTAIN_GRASP. Otherwise the policy
stops, the shield is switched off and the hand closes and must hold (``trials.closing``).
The outcome is a ``trials.outcome.TrialOutcome``.

A ``MovingHand`` moves the receiver's hand on its path (``hand.receiver_motion``) through
the approach: the simulation advances in ``PLACEMENT_PERIOD`` pieces, the hand placed at the
path's pose after each, re-shaping where the path changes the grasp (the hand's PD drives
its joints to the new grasp's waiting posture opened for the object the robot holds,
``station.receiver_target.opened_posture``, as in the env); the closing waits until the hand, as the station sees it (its filtered
``target.velocity`` where it has one), moves slower than ``closing_speed``, and closes to
the grasp the hand then has. The closing and the hold keep the hand where the approach left it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from handover_drake.control.clearance_shield import ClearanceShield
from handover_drake.control.loops import add_policy_loop
from handover_drake.control.twist_command import CONTROL_PERIOD
from handover_drake.geometry import pose_error, within_tolerances
from handover_drake.hand.receiver_motion import PLACEMENT_PERIOD, ReceiverPath, draw_receiver_path
from handover_drake.hand.receivers import get_receiver
from handover_drake.station.builder import HandoverStation, receiver_waiting_positions
from handover_drake.station.object_holds import AR10_PRESENT_POSTURE, presenting_joints
from handover_drake.station.receiver_target import opened_posture
from handover_drake.station.scenario import RECORDING_FPS
from handover_drake.trials.closing import TrialTiming, close_and_hold
from handover_drake.trials.outcome import SETTLE_STEPS, STEP_LIMIT, TrialOutcome, classify, regrasp_arrived
from handover_drake.tuning import CLOSING_GATE

PERCEPTION_STEPS = 2  # control steps after which the station's classifier has seen the waiting hand



@dataclass(frozen=True)
class MovingHand:
    """The receiver's motion in a handover (module docstring): its ``path``; ``regrasp`` the
    (waiting, closed) postures of the grasp the path changes to (needed where it changes);
    ``closing_speed`` (m/s) the hand's speed below which the closing may start."""

    path: ReceiverPath
    closing_speed: float
    regrasp: tuple | None = None

    def __post_init__(self):
        if len(self.path.grasps) > 1 and self.regrasp is None:
            raise ValueError("a path that changes the grasp needs the postures it changes to (regrasp)")

    @classmethod
    def draw(cls, scenario, seed: int, closing_speed: float) -> "MovingHand":
        """The hand of ``scenario`` moving as its ``receiver_motion`` on the path drawn from
        ``seed``; where it changes the grasp, to the new topology's template postures."""
        path = draw_receiver_path(scenario.receiver_motion, np.random.default_rng(seed),
                                  scenario.X_WHand.GetDeterministicValue(), scenario.topology)
        regrasp = None
        if len(path.grasps) > 1:
            regrasp = tuple(get_receiver(scenario.receiver).template_postures(path.grasps[-1][1]))
        return cls(path, closing_speed, regrasp)


# Called with the station's context after each control step (final False) and once at the
# end of the trial (final True), e.g. to grab camera frames.
Observer = Callable[[object, bool], None]


def run_policy_handover(station: HandoverStation, policy, closed_posture: np.ndarray,
                        shield: ClearanceShield | None = None, timing: TrialTiming | None = None, meshcat=None,
                        observer: Observer | None = None,
                        closing_gate: float = CLOSING_GATE, moving: MovingHand | None = None) -> TrialOutcome:
    """Runs one handover of ``policy`` (``act(observation) -> action``; a trained policy with its
    own observation size and twist scales, ``control.loops.add_policy_loop``) in ``station`` (a
    new Diagram wraps it; a scenario with ``target_from_keypoints``) and returns its outcome
    (its ``regrasp_arrived`` filled as the env's evaluation does).
    With ``meshcat`` the run is recorded there (the caller publishes it); ``observer`` sees the
    station's context after every control step and once at the end (``Observer``); ``moving``
    moves the receiver's hand (``MovingHand``)."""
    timing = timing or TrialTiming()
    scenario, handles, plant = station.scenario, station.handles, station.plant()
    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station)
    controller, twist, *_ = add_policy_loop(builder, station, policy, shield=shield)
    diagram = builder.Build()
    diagram.set_name("policy_handover")
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station_context = station.GetMyMutableContextFromRoot(context)
    plant_context = plant.GetMyMutableContextFromRoot(context)
    station.GetInputPort("ar10.position").FixValue(station_context, np.asarray(AR10_PRESENT_POSTURE))
    station.GetInputPort("receiver.position").FixValue(station_context, receiver_waiting_positions(scenario))
    # the robot presents the object as in the env's episodes (the wrist turned for the card)
    X_WO = station.set_sawyer_start(station_context, presenting_joints(scenario.object_name))
    twist.set_desired(twist.GetMyMutableContextFromRoot(context), X_WO)
    if moving is not None and moving.regrasp is not None:  # the new grasp opened for the held object, still waiting
        waiting_new, closed_new = moving.regrasp
        moving = dataclasses.replace(moving, regrasp=(opened_posture(
            station, station_context, moving.path.grasps[-1][1], waiting_new, closed_new, "keypoints",
            scenario.object_name), closed_new))
    if moving is not None:
        station.place_receiver(station_context, moving.path.X_WHand(0.0))
    simulator.Initialize()
    if meshcat is not None:
        meshcat.StartRecording(frames_per_second=RECORDING_FPS, set_visualizations_while_recording=False)
    max_contacts, steps, settle, uncertain = 0, 0, None, False
    waiting = receiver_waiting_positions(scenario)
    while steps < STEP_LIMIT:
        if moving is None:
            simulator.AdvanceTo((steps + 1) * CONTROL_PERIOD)
        else:
            _advance_moving(simulator, station, station_context, moving, waiting, (steps + 1) * CONTROL_PERIOD)
        steps += 1
        if observer is not None:
            observer(station_context, False)
        if steps >= PERCEPTION_STEPS and station.recognized_topology(station_context) is None:
            uncertain = True
            break
        max_contacts = max(max_contacts, station.receiver_contacts(station_context))
        if max_contacts:
            break
        X_WT = station.GetOutputPort("target.X_WT").Eval(station_context)
        distance, rotation_error = pose_error(plant.EvalBodyPoseInWorld(plant_context, handles.object_body), X_WT)
        if settle is None and within_tolerances(distance, rotation_error):
            settle = 0
        elif settle is not None:
            settle += 1
        if settle is not None and (distance <= closing_gate or settle >= SETTLE_STEPS) and (
                moving is None or _hand_speed(station, station_context, moving) < moving.closing_speed
                or settle >= SETTLE_STEPS):
            break
    X_WT = station.GetOutputPort("target.X_WT").Eval(station_context)
    distance, rotation_error = pose_error(plant.EvalBodyPoseInWorld(plant_context, handles.object_body), X_WT)
    within = within_tolerances(distance, rotation_error)
    recognized = station.recognized_topology(station_context)
    approach_time = context.get_time()
    hold = None
    if within and not max_contacts and not uncertain:
        controller.set_active(controller.GetMyMutableContextFromRoot(context), False)
        twist.set_shield_active(twist.GetMyMutableContextFromRoot(context), False)
        if moving is not None and moving.path.reshape_fraction(approach_time) > 0.5:
            closed_posture = moving.regrasp[1]  # the hand closes to the grasp it changed to
        hold = close_and_hold(simulator, station, station_context, closed_posture, timing)
    if observer is not None:
        observer(station_context, True)
    if meshcat is not None:
        meshcat.StopRecording()
    held = None if hold is None else hold.held
    status = classify(within_tolerances=within, touched=max_contacts > 0, ended=True, held=held,
                      grasp_uncertain=uncertain)
    return TrialOutcome(scenario.topology, status, distance, rotation_error, max_contacts, held=held,
                        hold_drift=None if hold is None else hold.drift, steps=steps, sim_time=approach_time,
                        recognized_topology=recognized, regrasp_arrived=regrasp_arrived(
                            None if moving is None else moving.path, scenario.topology, approach_time, within,
                            max_contacts > 0))


def _advance_moving(simulator, station, station_context, moving: MovingHand, waiting: np.ndarray,
                    end: float) -> None:
    """Advances to ``end`` in ``PLACEMENT_PERIOD`` pieces, the hand on its path after each."""
    time = simulator.get_context().get_time()
    while time < end - 1e-9:
        time = min(time + PLACEMENT_PERIOD, end)
        simulator.AdvanceTo(time)
        station.place_receiver(station_context, moving.path.X_WHand(time))
        if moving.path.reshape_fraction(time) > 0:
            station.GetInputPort("receiver.position").FixValue(
                station_context, moving.path.posture_at(time, waiting, moving.regrasp[0]))


def _hand_speed(station, station_context, moving: MovingHand) -> float:
    """The hand's speed as the station sees it: its filtered target's, else the path's (m/s)."""
    time = station_context.get_time()
    if station.HasOutputPort("target.velocity"):
        return float(np.linalg.norm(station.GetOutputPort("target.velocity").Eval(station_context)[3:]))
    return float(np.linalg.norm(moving.path.velocity(time)))
