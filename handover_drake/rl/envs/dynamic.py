"""The dynamic fidelity: the full station (MultibodyPlant contact dynamics) in a Simulator.

Diagram "handover_env": the station, a TwistCommand (actions -> ``sawyer.X_WO_desired``),
HandoverObservation, HumanHandContacts and HandoverReward. Exported: inputs ``actions``
(6) and ``target.X_WT`` (abstract: the episode's estimated target, fixed at reset);
outputs ``observations`` (7), ``reward`` (1), ``contact_count`` (1). One control step
advances the simulator by ``CONTROL_PERIOD``. ``close_and_hold`` is the paper's
physical success check: close the receiver's hand, release the grasp weld, hold.

The closing and the hold are simulated with a plant time step of at most
``HOLD_TIME_STEP``: a station whose scenario steps coarser (e.g. ``fast_hydroelastic``,
for the approach, where nothing touches the receiver's hand in a successful trial) hands
its state over to a twin station of that time step for ``close_and_hold`` and takes the
state back after it. A station at ``HOLD_TIME_STEP`` or finer simulates everything itself.
The twin draws into the same Meshcat as the station, so a recording shows the whole trial.

A moving receiver (``follow``, ``rl.envs.moving_receiver``): a control step advances in
``MOTION_SUBSTEP`` pieces, the receiver's mount set to the path's pose at the end of each
(the welded hand jumps there: the plant knows no velocity of it, so contact with the moving
hand has no friction from its motion), the target input moved with it; a regrasp commands
the re-shaping hand's joints (its PD drives them). The closing and the hold keep the hand
where the approach left it. Where the twist follows the target (``TwistScales.follow_target``)
the Diagram has the input ``target.V_WT`` (3), set with the target each piece.
"""

from __future__ import annotations

import copy

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.analysis import InitializeParams, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import PassThrough

from handover_drake.control.clearance_shield import ClearanceShield
from handover_drake.control.handover_reward import (
    RewardWeights,
)
from handover_drake.control.loops import add_handover_loop
from handover_drake.control.twist_command import (
    CONTROL_PERIOD,
    TwistScales,
)
from handover_drake.hand.receiver_motion import ReceiverPath
from handover_drake.rl.envs.episodes import EpisodeSpec
from handover_drake.rl.envs.moving_receiver import MovingReceiver
from handover_drake.station.builder import HandoverStation, MakeHandoverStation
from handover_drake.station.contacts import object_clearance
from handover_drake.hand.receiver_motion import PLACEMENT_PERIOD
from handover_drake.station.object_holds import AR10_PRESENT_POSTURE
from handover_drake.station.receiver_target import receiver_target
from handover_drake.trials.closing import Hold, TrialTiming, close_and_hold

# s: the coarsest plant time step of the closing and the hold. At 5 ms and 10 ms SAP let
# a ball that the 1 ms and 2 ms steps keep in the receiver's fingertips fall out of them
# (benchmarks/dynamic_fidelity.py).
HOLD_TIME_STEP = 0.002
MOTION_SUBSTEP = PLACEMENT_PERIOD


class _Loop:
    """One station in the handover_env Diagram (module docstring) with its Simulator and
    the contexts and systems that DynamicHandover reaches into."""

    def __init__(self, station: HandoverStation, scales: TwistScales, weights: RewardWeights,
                 shield: ClearanceShield | None):
        self.station = station
        builder = DiagramBuilder()
        builder.AddNamedSystem("station", station)
        target = builder.AddNamedSystem("target", PassThrough(AbstractValue.Make(RigidTransform())))
        self.twist, observation, contacts, reward = add_handover_loop(
            builder, station, target.get_output_port(), scales, weights, shield)
        if station.HasInputPort("target.X_WT"):
            builder.Connect(target.get_output_port(), station.GetInputPort("target.X_WT"))
        builder.ExportInput(target.get_input_port(), "target.X_WT")
        if scales.follow_target:
            builder.ExportInput(self.twist.GetInputPort("V_WT"), "target.V_WT")
        builder.ExportInput(self.twist.GetInputPort("actions"), "actions")
        builder.ExportOutput(observation.get_output_port(), "observations")
        builder.ExportOutput(reward.get_output_port(), "reward")
        builder.ExportOutput(contacts.get_output_port(), "contact_count")
        self.diagram = builder.Build()
        self.diagram.set_name("handover_env")
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.station_context = station.GetMyMutableContextFromRoot(self.context)
        self.plant = station.plant()
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)

    def take_over(self, other: _Loop) -> None:
        """Continues ``other`` (a Diagram of the same structure) from where it is: its time,
        state and fixed inputs and the grasp weld's status, the clearance shield off (as
        ``close_and_hold`` leaves it); the simulator resumes without initialization events
        (the differential IK keeps its integrated joints)."""
        self.context.SetTime(other.context.get_time())
        self.context.SetContinuousState(other.context.get_continuous_state_vector().CopyToVector())
        self.context.get_mutable_discrete_state().SetFrom(other.context.get_discrete_state())
        self.context.get_mutable_abstract_state().SetFrom(other.context.get_abstract_state())
        held = other.plant.GetConstraintActiveStatus(other.plant_context, other.station.handles.grasp_weld)
        self.plant.SetConstraintActiveStatus(self.plant_context, self.station.handles.grasp_weld, held)
        self.twist.set_shield_active(self.twist.GetMyMutableContextFromRoot(self.context), False)
        mount = self.station.handles.receiver_mount  # a moving receiver's hand stays where it is
        mount.SetPoseInParentFrame(self.plant_context, other.station.handles.receiver_mount.GetPoseInParentFrame(
            other.plant_context))
        for name in ("ar10.position", "receiver.position"):
            self.station.GetInputPort(name).FixValue(
                self.station_context, other.station.GetInputPort(name).Eval(other.station_context))
        for name in ("target.X_WT", "target.V_WT", "actions"):
            if self.diagram.HasInputPort(name):
                self.diagram.GetInputPort(name).FixValue(self.context,
                                                         other.diagram.GetInputPort(name).Eval(other.context))
        self.simulator.Initialize(InitializeParams(suppress_initialization_events=True))


class DynamicHandover:
    """One station simulated with contact dynamics; the same interface as
    KinematicHandover (``reset``, ``step``, ``X_WO``, ``X_WT``, ``contact_count``,
    ``object_clearance``)
    plus ``close_and_hold`` and ``simulator``. ``meshcat``: the Meshcat that ``station``
    draws into, for the twin of the closing and the hold (module docstring)."""

    def __init__(self, station: HandoverStation, scales: TwistScales, weights: RewardWeights = RewardWeights(),
                 shield: ClearanceShield | None = None, meshcat=None):
        self.station = station
        self._meshcat = meshcat
        self._loop = _Loop(station, scales, weights, shield)
        self._hold_loop_args = (scales, weights, shield)
        self._hold_loop = None
        self.diagram, self.simulator = self._loop.diagram, self._loop.simulator
        self._context, self._station_context = self._loop.context, self._loop.station_context
        self._plant, self._plant_context = self._loop.plant, self._loop.plant_context
        self._twist = self._loop.twist
        sawyer = station.handles.sawyer
        self._lower = self._plant.GetPositionsFromArray(sawyer, self._plant.GetPositionLowerLimits())
        self._upper = self._plant.GetPositionsFromArray(sawyer, self._plant.GetPositionUpperLimits())
        self.X_WT = RigidTransform()
        self.closed_posture = None
        self._moving = None
        self._episode = None

    @property
    def X_WO(self) -> RigidTransform:
        return self._plant.EvalBodyPoseInWorld(self._plant_context, self.station.handles.object_body)

    def reset(self, spec: EpisodeSpec, target_source: str) -> None:
        handles, plant, context = self.station.handles, self._plant, self._plant_context
        self._moving, self._episode = None, (spec, target_source)
        self.diagram.SetDefaultContext(self._context)  # the receiver's mount at its default, the waiting pose too
        self._context.SetTime(0.0)
        handles.receiver_hand.set_posture(plant, context, handles.receiver, spec.waiting_posture)
        q = np.clip(spec.sawyer_start, self._lower, self._upper)
        X_WO = self.station.set_sawyer_start(self._station_context, q)
        self._twist.set_desired(self._twist.GetMyMutableContextFromRoot(self._context), X_WO)
        self.station.set_object_held(self._station_context, True)
        self.station.GetInputPort("ar10.position").FixValue(self._station_context, np.asarray(AR10_PRESENT_POSTURE))
        self.station.GetInputPort("receiver.position").FixValue(self._station_context, spec.waiting_posture)
        self.closed_posture = spec.closed_posture
        self.X_WT = receiver_target(self.station, self._station_context, spec.topology, target_source)
        self.diagram.GetInputPort("target.X_WT").FixValue(self._context, self.X_WT)
        self._fix_target_velocity(np.zeros(3))
        self.diagram.GetInputPort("actions").FixValue(self._context, np.zeros(6))
        self.simulator.Initialize()

    def _fix_target_velocity(self, v_WT: np.ndarray) -> None:
        """The twist's feed-forward of the target's velocity (where it follows the target)."""
        if self.diagram.HasInputPort("target.V_WT"):
            self.diagram.GetInputPort("target.V_WT").FixValue(self._context, v_WT)

    def follow(self, path: ReceiverPath, regrasp: tuple | None = None, way_in: float = 0.0) -> None:
        """From now (after ``reset``, at time 0) the receiver moves on ``path`` (module
        docstring); ``regrasp``: (topology, waiting posture, closed posture) of its new grasp;
        ``way_in``: how far back (m) the held object goes before its new target."""
        if path.is_static:
            return
        spec, target_source = self._episode
        self._moving = MovingReceiver(
            self.station, self._station_context, self._plant_context, path, self.X_WT, target_source,
            spec.waiting_posture,
            lambda q: self.station.GetInputPort("receiver.position").FixValue(self._station_context, q), regrasp,
            way_in)
        self._place_receiver()

    @property
    def V_WT(self) -> np.ndarray:
        """The target's translational velocity now (3, m/s, world; zero for a still receiver)."""
        return np.zeros(3) if self._moving is None else self._moving.velocity(self._context.get_time())

    def _place_receiver(self) -> None:
        self.X_WT = self._moving.place(self._context.get_time(), self.X_WO)
        self.diagram.GetInputPort("target.X_WT").FixValue(self._context, self.X_WT)
        self._fix_target_velocity(self.V_WT)
        if self._moving.closed_posture is not None:  # the grasp changed
            self.closed_posture = self._moving.closed_posture

    def step(self, action) -> None:
        self.diagram.GetInputPort("actions").FixValue(self._context, np.asarray(action, dtype=float))
        start = self._context.get_time()
        if self._moving is None:
            self.simulator.AdvanceTo(start + CONTROL_PERIOD)
            return
        pieces = int(round(CONTROL_PERIOD / MOTION_SUBSTEP))
        for piece in range(1, pieces + 1):
            self.simulator.AdvanceTo(start + CONTROL_PERIOD * piece / pieces)
            self._place_receiver()

    def object_clearance(self, X_WO: RigidTransform) -> float:
        """``contacts.object_clearance`` of the object at ``X_WO`` (m)."""
        return object_clearance(self.station, self._station_context, X_WO)

    def contact_count(self) -> int:
        return int(round(self.diagram.GetOutputPort("contact_count").Eval(self._context)[0]))

    def reward(self) -> float:
        return float(self.diagram.GetOutputPort("reward").Eval(self._context)[0])

    def close_and_hold(self, timing: TrialTiming = TrialTiming()) -> Hold:
        """Closes the receiver's hand (``timing.close`` s, the arm holding still), releases
        the grasp weld and simulates ``timing.hold`` s (``trials.closing.close_and_hold``). The clearance
        shield, if any, is off from here to the next reset: the receiver's hand closing on
        the object is the handover. Simulated at most at ``HOLD_TIME_STEP`` (module
        docstring); this env's context is left at the end of the hold either way."""
        self.diagram.GetInputPort("actions").FixValue(self._context, np.zeros(6))
        self._fix_target_velocity(np.zeros(3))  # the hand stays where the approach left it
        self._twist.set_shield_active(self._twist.GetMyMutableContextFromRoot(self._context), False)
        if self.station.scenario.plant_config.time_step <= HOLD_TIME_STEP:
            return close_and_hold(self.simulator, self.station, self._station_context, self.closed_posture, timing)
        hold = self._fine_loop()
        hold.take_over(self._loop)
        result = close_and_hold(hold.simulator, hold.station, hold.station_context, self.closed_posture, timing)
        self._loop.take_over(hold)
        return result

    def _fine_loop(self) -> _Loop:
        """The twin of this env's Diagram around a station of time step ``HOLD_TIME_STEP``
        (built on first use)."""
        if self._hold_loop is None:
            scenario = self.station.scenario
            plant_config = copy.copy(scenario.plant_config)
            plant_config.time_step = HOLD_TIME_STEP
            station = MakeHandoverStation(scenario.replace(plant_config=plant_config), self._meshcat)
            self._hold_loop = _Loop(station, *self._hold_loop_args)
        return self._hold_loop
