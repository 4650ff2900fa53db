"""The kinematic fidelity: no dynamics, the arm set by differential IK, contacts from SceneGraph.

Per control step the action moves the desired object pose (``integrate_twist``), a
damped-least-squares differential IK step on the Sawyer control plant (the arm alone,
with the held object's frame; two iterations with the Jacobian of the first) moves the 7
joints toward it, clipped to the joint limits, and the object follows the flange rigidly
(it is held). The arm covers the
fraction ``response`` of the way from the current to the desired pose in one step: a
first-order lag, which with the default (``tuning.KINEMATIC_ARM_RESPONSE``) reproduces
the dynamic fidelity's step response; ``response=1`` tracks exactly. The station's plant
context is then set to those positions (the receiver's posture set once at reset)
and the contact points between the human hand and the robot or the object are the
penetrating point pairs of ``QueryObject.ComputePointPairPenetration``; the station's
context filters every other pair out of its queries (``contacts.query_only_pairs_between``),
so that the query skips them. With a ``touch_margin`` (a training option) the pairs of the
AR10 or the object with the hand that are apart by less than it count as well. With a
``shield`` (``control.clearance_shield``) the desired pose of each step is shielded against
the AR10's and the object's pairs with the hand, a moving hand's motion over the step with them.

A moving receiver (``follow``'s ``hand.receiver_motion.ReceiverPath``) is placed after each
step's arm motion at the path's pose of the episode's time (``rl.envs.moving_receiver``), so
the contact queries and the shield see the hand where it is and the target moves with it;
a regrasp sets the re-shaping hand's joints.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, inv
from pydrake.multibody.tree import JacobianWrtVariable

from handover_drake.control.clearance_shield import (
    ClearanceShield,
    close_pairs,
    hand_motion_over_step,
    shielded_pose,
)
from handover_drake.control.twist_command import CONTROL_PERIOD, TwistScales, integrate_twist
from handover_drake.geometry import rotation_about
from handover_drake.hand.receiver_motion import ReceiverPath
from handover_drake.rl.envs.episodes import EpisodeSpec
from handover_drake.rl.envs.moving_receiver import MovingReceiver
from handover_drake.station.builder import HandoverStation, MakeSawyerControlPlant
from handover_drake.station.contacts import (
    collision_geometries,
    object_clearance,
    query_only_pairs_between,
)
from handover_drake.station.receiver_target import receiver_target
from handover_drake.tuning import KINEMATIC_ARM_RESPONSE

IK_DAMPING = 1e-3
_IK_DAMPING_MATRIX = IK_DAMPING * np.eye(6)
_FRAME_ORIGIN = np.zeros(3)  # the point of the held frame whose velocity the IK's Jacobian gives
DEFAULT_RESPONSE = KINEMATIC_ARM_RESPONSE
IK_ITERATIONS = 2
START_IK_ITERATIONS = 80  # at most, to reach a curriculum start pose from the neutral arm (7 or so suffice)
IK_TOLERANCE = 1e-10  # m, rad: the iterations stop once the pose error's norm is below it


def _interpolate(X_A: RigidTransform, X_B: RigidTransform, fraction: float) -> RigidTransform:
    """The pose ``fraction`` of the way from X_A to X_B (straight line, rotation about one axis)."""
    R_A, p_A = X_A.rotation(), X_A.translation()
    R_AB = R_A.InvertAndCompose(X_B.rotation()).ToAngleAxis()
    R = R_A @ rotation_about(R_AB.axis(), fraction * R_AB.angle())
    return RigidTransform(R, p_A + fraction * (X_B.translation() - p_A))


class KinematicHandover:
    """One station driven kinematically. ``reset(spec, target_source)`` poses the
    receiver and the arm (and with a ``path`` the receiver's motion); ``step(action)`` moves
    them; ``X_WO``, ``X_WT``, ``V_WT`` (the target's translational velocity), ``time``,
    ``contact_count``, ``closed_posture``, ``arm_positions``, ``station_context`` describe the
    current state; ``move_arm_toward(X_WO)`` places the object by IK."""

    def __init__(self, station: HandoverStation, scales: TwistScales, response: float = DEFAULT_RESPONSE,
                 shield: ClearanceShield | None = None, touch_margin: float | None = None):
        if not 0.0 < response <= 1.0:
            raise ValueError(f"arm response must be in (0, 1], got {response}")
        self.station = station
        self._scales = scales
        self._shield = shield
        self._touch_margin = touch_margin
        self._response = float(response)
        handles = station.handles
        self._handles = handles
        self._plant = station.plant()
        self._context = station.CreateDefaultContext()
        self._plant_context = self._plant.GetMyMutableContextFromRoot(self._context)
        self._control_plant = MakeSawyerControlPlant(handles, station.scenario)
        self._control_context = self._control_plant.CreateDefaultContext()
        self._held_frame = self._control_plant.GetFrameByName("held_object")
        self._world_frame = self._control_plant.world_frame()
        self._q_lower = self._control_plant.GetPositionLowerLimits()
        self._q_upper = self._control_plant.GetPositionUpperLimits()
        self._query_port = station.GetOutputPort("query_object")
        self._human = collision_geometries(self._plant, [handles.receiver])
        self._shielded = collision_geometries(self._plant, [handles.ar10, handles.object])
        query_only_pairs_between(handles.scene_graph, handles.scene_graph.GetMyMutableContextFromRoot(self._context),
                                 self._human, self._shielded | collision_geometries(self._plant, [handles.sawyer]))
        self.X_WT = RigidTransform()
        self.X_WO = RigidTransform()
        self._X_WD = RigidTransform()
        self.closed_posture = None
        self._moving = None
        self._target_source = None
        self._waiting_posture = None
        self._receiver_places = None  # Receiver.position_places of the station's receiver, found once
        self.time = 0.0

    def reset(self, spec: EpisodeSpec, target_source: str) -> None:
        """Poses the receiver of ``spec``, still at its waiting pose, and the arm."""
        self.time = 0.0
        self._target_source = target_source
        if self._moving is not None:
            self._moving.restore()
            self._moving = None
        self._set_receiver_posture(spec.waiting_posture)
        self._waiting_posture = spec.waiting_posture
        self.closed_posture = spec.closed_posture
        self.X_WT = receiver_target(self.station, self._context, spec.topology, target_source)
        self._set_arm(np.clip(spec.sawyer_start, self._q_lower, self._q_upper))
        if spec.X_TO_start is not None:
            self.move_arm_toward(self.X_WT @ spec.X_TO_start, START_IK_ITERATIONS)
        self._X_WD = self.X_WO

    def follow(self, path: ReceiverPath, regrasp: tuple | None = None, way_in: float = 0.0) -> None:
        """From now (after ``reset``, at time 0) the receiver moves on ``path``; ``regrasp``
        (topology, waiting posture, closed posture) is the grasp it changes to at the path's
        second ``grasps`` time, ``way_in`` how far back (m) the held object goes before its new
        target (``rl.envs.moving_receiver``)."""
        if path.is_static:
            return
        self._moving = MovingReceiver(self.station, self._context, self._plant_context, path, self.X_WT,
                                      self._target_source, self._waiting_posture, self._set_receiver_posture, regrasp,
                                      way_in)
        self._move_receiver()

    @property
    def regrasp_target(self) -> RigidTransform | None:
        """The new grasp's own target once a moving receiver changed grasp (``X_WT`` is the
        backed-off one on the way in until the object reaches it); None before."""
        return None if self._moving is None else self._moving.X_WT_seat

    @property
    def V_WT(self) -> np.ndarray:
        """The target's translational velocity now (3, m/s, world; zero for a still receiver)."""
        return np.zeros(3) if self._moving is None else self._moving.velocity(self.time)

    def _set_receiver_posture(self, q) -> None:
        """The receiver hand's ``Receiver.set_posture`` of the actuated joints ``q``, as one
        ``SetPositions`` of its model instance (``Receiver.position_places`` found once)."""
        plant, instance, receiver = self._plant, self._handles.receiver, self._handles.receiver_hand
        if self._receiver_places is None:
            self._receiver_places = receiver.position_places(plant, instance)
        receiver.set_posture(plant, self._plant_context, instance, q, self._receiver_places)

    def _move_receiver(self) -> None:
        if self._moving is not None:
            self.X_WT = self._moving.place(self.time, self.X_WO)
            if self._moving.closed_posture is not None:  # the grasp changed
                self.closed_posture = self._moving.closed_posture

    def step(self, action) -> None:
        X_WD = integrate_twist(self._X_WD, action, self.X_WT, self.X_WO, self._scales, self.V_WT)
        if self._shield is not None:
            hand_motion = hand_motion_over_step(self.V_WT, CONTROL_PERIOD, self._response)
            pairs = close_pairs(self._query_port.Eval(self._context), self._human, self._shielded,
                                self._shield.query_horizon(hand_motion))
            X_WD = shielded_pose(self.X_WO, X_WD, pairs, self._shield, hand_motion)
        self._X_WD = X_WD
        self.move_arm_toward(_interpolate(self.X_WO, self._X_WD, self._response), IK_ITERATIONS,
                             refresh_jacobian=False)
        self.time += CONTROL_PERIOD
        self._move_receiver()

    def move_arm_toward(self, X_WGoal: RigidTransform, iterations: int = START_IK_ITERATIONS,
                        refresh_jacobian: bool = True) -> None:
        """Up to ``iterations`` damped-least-squares IK steps from the current arm joints
        toward ``X_WGoal`` (fewer once the error is below ``IK_TOLERANCE``): with
        ``refresh_jacobian`` the Jacobian of each iteration's joints (Gauss-Newton), without
        it the first one's throughout (a chord method, for the small moves of a control step:
        a median residual of 0.02 mm against Gauss-Newton's 0.01 after 2 iterations, with one
        Jacobian and one solve)."""
        q, X_WO = self._q, self.X_WO  # the control context is at q, the held frame at X_WO (``_set_arm``)
        plant, context, frame = self._control_plant, self._control_context, self._held_frame
        R_WGoal, p_WGoal = X_WGoal.rotation(), X_WGoal.translation()
        error = np.empty(6)
        for iteration in range(iterations):
            rotation_error = (R_WGoal @ X_WO.rotation().inverse()).ToAngleAxis()
            error[:3], error[3:] = rotation_error.axis() * rotation_error.angle(), p_WGoal - X_WO.translation()
            if error.dot(error) < IK_TOLERANCE ** 2:
                break
            if refresh_jacobian or iteration == 0:
                J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kQDot, frame, _FRAME_ORIGIN,
                                                      self._world_frame, self._world_frame)
                J_damped_pinv = J.T @ inv(J @ J.T + _IK_DAMPING_MATRIX)
            q = np.minimum(np.maximum(q + J_damped_pinv @ error, self._q_lower), self._q_upper)  # np.clip, faster
            plant.SetPositions(context, q)
            X_WO = frame.CalcPoseInWorld(context)
        if not np.isfinite(q).all():
            raise RuntimeError("kinematic differential IK produced non-finite joint positions")
        self._place_arm(q, X_WO)

    def place(self, receiver_positions: np.ndarray, q: np.ndarray, X_WO: RigidTransform) -> None:
        """Sets the station to the receiver's joint positions (the plant's, of its model
        instance), the arm at ``q`` and the held object at ``X_WO`` (the pose of
        ``held_object`` at ``q``): another episode's state, for the batched env's contact
        queries (``rl.envs.batched``)."""
        self._plant.SetPositions(self._plant_context, self._handles.receiver, receiver_positions)
        self._control_plant.SetPositions(self._control_context, q)
        self._place_arm(q, X_WO)

    @property
    def receiver_positions(self) -> np.ndarray:
        """The receiver's joint positions in the station's plant (its model instance's)."""
        return self._plant.GetPositions(self._plant_context, self._handles.receiver)

    @property
    def control_plant(self):
        """The Sawyer control plant that the differential IK linearises (``held_object`` frame)."""
        return self._control_plant

    @property
    def arm_positions(self) -> np.ndarray:
        """The Sawyer's 7 joint positions now."""
        return self._q.copy()

    @property
    def station_context(self):
        """The station's context (the receiver's posture, the arm, the object)."""
        return self._context

    def object_clearance(self, X_WO: RigidTransform) -> float:
        """``contacts.object_clearance`` of the object at ``X_WO`` (m)."""
        return object_clearance(self.station, self._context, X_WO)

    def contact_count(self) -> int:
        """The penetrating point pairs between the human hand and the robot or the object
        (the only pairs the station's context lets its queries consider), and with a
        ``touch_margin`` the AR10's and the object's pairs with the hand apart by less."""
        query = self._query_port.Eval(self._context)
        count = len(query.ComputePointPairPenetration())
        if self._touch_margin is not None:
            count += sum(0.0 <= pair.distance < self._touch_margin
                         for pair in close_pairs(query, self._human, self._shielded, self._touch_margin))
        return count

    def _set_arm(self, q: np.ndarray) -> None:
        self._control_plant.SetPositions(self._control_context, q)
        self._place_arm(q, self._held_frame.CalcPoseInWorld(self._control_context))

    def _place_arm(self, q: np.ndarray, X_WO: RigidTransform) -> None:
        """Records the arm at ``q`` (the control context's positions already), the held
        object at ``X_WO`` (its pose there), and sets the station's plant to them."""
        self._q = q
        self.X_WO = X_WO
        self._plant.SetPositions(self._plant_context, self._handles.sawyer, q)
        self._plant.SetFreeBodyPose(self._plant_context, self._handles.object_body, X_WO)
