"""The 6-D action in [-1, 1] as a bounded increment of the held object's desired pose.

Scales (``TwistScales``, defaults): translation 0.01 m and rotation 0.05 rad per
control step (0.1 s, i.e. at most 0.1 m/s and 0.5 rad/s). The increments are
expressed in the target frame T, the frame of the observation, so that the same
policy serves every target orientation: ``a[:3]`` moves the desired object origin
along T's x, y, z, ``a[3:]`` rotates the desired object about T's x, y, z axes
(about the object's origin): p_TD += s_p a[:3], R_TD <- Rot(s_r a[3:]) R_TD.
Anti-windup: the desired pose is kept within ``max_lead`` steps of the measured one
(the arm may lag or stop at a joint limit), so the command never runs away.

Slowing down near the hand: within ``slowdown_radius`` (default 3 cm) of the target the
translation step shrinks in proportion to the object's distance d from the target, to
``translation * max(d / slowdown_radius, slowest)`` (1 mm per step at the target by
default), and the lead with it, as speed and separation monitoring slows a robot near a
person (ISO/TS 15066). It also bounds the overshoot: without it a policy that comes in at
full speed ran the object up to 9 mm past the target into the palm of the dynamic
station, the desired pose running a full step ahead when the policy stopped.
``slowdown_radius=0`` turns it off.

Following a moving target (``follow_target``): the desired pose is carried with the target's
translational velocity over each step (a feed-forward, ``v_WT``), before the increment, and
the lead is measured from the measured pose carried likewise; the increments, their slowdown
and the lead then bound the motion *relative to the target* (a receiver's hand moving at a
few cm/s near the target would otherwise outrun the 1 mm steps there). Off, or for a still
target, the command is the one above.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from handover_drake.control.clearance_shield import (
    ClearanceShield,
    close_pairs,
    hand_motion_over_step,
    shielded_pose,
)
from handover_drake.control.handover_observation import pose_from_free_body_state
from handover_drake.geometry import rotation_about, rotation_from_vector, vector_length
from handover_drake.tuning import KINEMATIC_ARM_RESPONSE

ACTION_SIZE = 6
CONTROL_PERIOD = 0.1  # s


@dataclass(frozen=True)
class TwistScales:
    """Largest increment per control step: ``translation`` (m), ``rotation`` (rad);
    ``max_lead``: how many steps the desired pose may run ahead of the measured one;
    ``slowdown_radius`` (m, 0: off) and ``slowest`` (a fraction of ``translation``): the
    slowdown near the target; ``follow_target``: carry the desired pose with the target's
    velocity (module docstring)."""

    translation: float = 0.01
    rotation: float = 0.05
    max_lead: float = 2.0
    slowdown_radius: float = 0.03
    slowest: float = 0.1
    follow_target: bool = False

    def __post_init__(self):
        if (self.translation <= 0 or self.rotation <= 0 or self.max_lead < 1 or self.slowdown_radius < 0
                or not 0 < self.slowest <= 1):
            raise ValueError(f"twist scales must be positive (max_lead >= 1, slowdown_radius >= 0, "
                             f"slowest in (0, 1]), got {self}")

    def translation_step(self, distance: float) -> float:
        """The largest translation increment (m) with the object ``distance`` (m) from the target."""
        if self.slowdown_radius == 0:
            return self.translation
        return self.translation * min(1.0, max(distance / self.slowdown_radius, self.slowest))


def integrate_twist(X_WD: RigidTransform, action, X_WT: RigidTransform, X_WO: RigidTransform,
                    scales: TwistScales = TwistScales(), v_WT=None) -> RigidTransform:
    """The next desired object pose: ``X_WD`` moved by the clipped ``action`` (in T; the
    translation slowed near ``X_WT``), then pulled back to within ``max_lead`` increments
    of the measured ``X_WO``; with ``scales.follow_target`` both carried first by the
    target's velocity ``v_WT`` (3, m/s, world) over one control period."""
    a = np.minimum(np.maximum(np.asarray(action, dtype=float), -1.0), 1.0)  # np.clip, without its overhead
    if a.shape != (ACTION_SIZE,) or not np.isfinite(a).all():
        raise ValueError(f"action must be 6 finite numbers, got {action!r}")
    R_WT = X_WT.rotation().matrix()  # a 3x3 array: ``@`` on it skips RotationMatrix.multiply's wrapper
    R_WO, p_WO = X_WO.rotation(), X_WO.translation()
    translation = scales.translation_step(vector_length(p_WO - X_WT.translation()))
    p_WD = X_WD.translation() + R_WT @ (translation * a[:3])
    if scales.follow_target and v_WT is not None:
        carried = np.asarray(v_WT, dtype=float) * CONTROL_PERIOD
        p_WD, p_WO = p_WD + carried, p_WO + carried
    R_WD = rotation_from_vector(R_WT @ (scales.rotation * a[3:])) @ X_WD.rotation()

    lead_p, lead_r = scales.max_lead * translation, scales.max_lead * scales.rotation
    offset = p_WD - p_WO
    lead = vector_length(offset)
    if lead > lead_p:
        p_WD = p_WO + offset * (lead_p / lead)
    R_OD = R_WO.InvertAndCompose(R_WD).ToAngleAxis()
    if R_OD.angle() > lead_r:
        R_WD = R_WO @ rotation_about(R_OD.axis(), lead_r)
    return RigidTransform(R_WD, p_WD)


class TwistCommand(LeafSystem):
    """Inputs ``actions`` (6, in [-1, 1]), ``X_WT`` (abstract RigidTransform, the
    target) and ``object_state`` (13, the measured held object); output
    ``X_WO_desired`` (abstract RigidTransform) for the station's differential IK; with
    ``scales.follow_target`` also ``V_WT`` (3, the target's translational velocity, m/s).

    The desired pose is abstract state, updated every ``period`` seconds (offset 0)
    by ``integrate_twist``; ``set_desired(context, X_WO)`` initialises it (at reset,
    to the object's pose). With a ``shield`` (``control.clearance_shield``) the system also
    has the input ``query_object`` (the station's SceneGraph query) and each update is
    shielded against the pairs of ``robot`` and ``human`` geometries (GeometryId sets) while
    the context's parameter ``shield_active`` is on (the default): ``set_shield_active(context,
    False)`` turns it off when the receiver's hand closes on the object, which the shield
    would otherwise take for the robot closing in (the arm then follows the object). With
    ``V_WT`` the shield gives way to the receiver's hand moving at that velocity
(``clearance_shield.hand_motion_over_step`` with the dynamic arm's step response).
    """

    def __init__(self, scales: TwistScales = TwistScales(), period: float = CONTROL_PERIOD,
                 shield: ClearanceShield | None = None, human: set = frozenset(), robot: set = frozenset()):
        super().__init__()
        self._scales, self._period = scales, period
        self._shield, self._human, self._robot = shield, set(human), set(robot)
        self.DeclareVectorInputPort("actions", ACTION_SIZE)
        self.DeclareAbstractInputPort("X_WT", AbstractValue.Make(RigidTransform()))
        self.DeclareVectorInputPort("object_state", 13)
        if scales.follow_target:
            self.DeclareVectorInputPort("V_WT", 3)
        if shield is not None:
            self.DeclareAbstractInputPort("query_object", AbstractValue.Make(QueryObject()))
        self._shield_active = self.DeclareNumericParameter(BasicVector([1.0]))
        self._desired = self.DeclareAbstractState(AbstractValue.Make(RigidTransform()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareAbstractOutputPort("X_WO_desired", lambda: AbstractValue.Make(RigidTransform()),
                                       self._output, prerequisites_of_calc={self.abstract_state_ticket(self._desired)})

    def set_desired(self, context, X_WO: RigidTransform) -> None:
        context.get_mutable_abstract_state(self._desired).set_value(X_WO)

    def set_shield_active(self, context, active: bool) -> None:
        context.get_mutable_numeric_parameter(self._shield_active).SetAtIndex(0, float(active))

    def _update(self, context, state) -> None:
        X_WD = context.get_abstract_state(self._desired).get_value()
        X_WO = pose_from_free_body_state(self.GetInputPort("object_state").Eval(context))
        X_WT = self.GetInputPort("X_WT").Eval(context)
        action = self.GetInputPort("actions").Eval(context)
        v_WT = self.GetInputPort("V_WT").Eval(context) if self._scales.follow_target else None
        X_WD = integrate_twist(X_WD, action, X_WT, X_WO, self._scales, v_WT)
        if self._shield is not None and context.get_numeric_parameter(self._shield_active)[0]:
            hand_motion = np.zeros(3) if v_WT is None else hand_motion_over_step(v_WT, self._period,
                                                                                  KINEMATIC_ARM_RESPONSE)
            pairs = close_pairs(self.GetInputPort("query_object").Eval(context), self._human, self._robot,
                                self._shield.query_horizon(hand_motion))
            X_WD = shielded_pose(X_WO, X_WD, pairs, self._shield, hand_motion)
        state.get_mutable_abstract_state(self._desired).set_value(X_WD)

    def _output(self, context, output) -> None:
        output.set_value(context.get_abstract_state(self._desired).get_value())
