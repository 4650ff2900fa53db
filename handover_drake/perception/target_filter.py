"""TargetPoseFilter: a constant-velocity Kalman filter on a target pose measured by a camera.

The target (the object pose the receiver's hand waits for) is measured once a camera frame,
sometimes badly (a low-confidence fit) or not at all (the robot hides the hand). The filter
keeps two constant-velocity models, each a 3-D quantity and its rate with white-noise
acceleration (the discretised continuous white-noise acceleration model of Bar-Shalom, Li &
Kirubarajan 2001, "Estimation with Applications to Tracking and Navigation", Wiley):

- the position p (m) and its velocity v;
- the orientation, as a rotation-vector error e about the current estimate R (an error-state,
  multiplicative filter: e is folded into R after every update) and the angular velocity w.

A frame whose ``confidence`` is below ``min_confidence`` is not a measurement: the filter
predicts through it and its covariance grows (its velocities decaying with the config's
``hidden_velocity_time``: a hidden hand that keeps moving at first and then stops). An accepted frame's measurement noise is the
config's divided by its confidence. A measurement whose innovation lies beyond the chi-square
``innovation_gate`` (3 degrees of freedom) is rejected as an outlier, unless ``reacquire_frames``
frames in a row were: then the filter starts again at the measurement. A change of the
``topology`` input (the grasp, hence the target, changed) starts it again too.

With a ``near_robot_gate`` (> 0) a frame the robot may hide (the detector's
``near_robot_confidence``: its keypoints touch the robot's pixels, so its confidence is 0) is
measured when it agrees with the prediction: its innovation within that chi-square bound, with
the same noise model; one that does not is no measurement (it neither starts nor restarts the
filter, nor counts towards ``reacquire_frames``).

Drake's own estimators (``SteadyStateKalmanFilter``, ``LuenbergerObserver``) keep a fixed gain,
so their uncertainty cannot grow through an occlusion: this one propagates its covariance.
"""


from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, EventStatus, LeafSystem

from handover_drake.geometry import rotation_from_vector

CHI2_3DOF_999 = 16.27  # the 99.9 % quantile of chi-square with 3 degrees of freedom


@dataclass
class TargetFilterConfig:
    """The filter's noise model and gates (module docstring). ``position_noise`` (m) and
    ``orientation_noise`` (rad): one frame's measurement standard deviation at confidence 1;
    ``acceleration`` (m/s^2 per sqrt(Hz)) and ``angular_acceleration`` (rad/s^2 per sqrt(Hz)):
    the white-noise acceleration's spectral density; ``initial_speed`` (m/s) and
    ``initial_angular_speed`` (rad/s): the velocity's standard deviation when the filter
    starts; ``min_confidence``: frames below it are no measurement; ``innovation_gate``: the
    chi-square bound of an accepted innovation (0: no gate); ``reacquire_frames``: rejected
    frames in a row after which the filter starts again at the measurement;
    ``hidden_velocity_time`` (s): the e-folding time of the velocities while the filter predicts
    without a measurement (inf: they stay as they were); ``near_robot_gate``: the chi-square
    bound within which a frame near the robot is measured (0: never, such frames are no
    measurement; at most ``innovation_gate`` where that is set). ``acceleration``
    0.5 was chosen among 0.25-2 on validation draws of reach paths (seeds 100-104) measured with
    1 mm of noise (the rendered detector's at the waiting hand): the smallest that follows a
    reach to within 1 cm half-way between frames (9 mm; 0.25: 18 mm), its speed estimate of the
    waiting hand 1.8 cm/s on average (at most 3.5), below the closing's 5 cm/s (1 and 2: up to
    5 and 6 cm/s), and single bad frames of the camera loop pass less often into the estimate.
    The noises are the detector's with room for a moving, partly hidden hand."""

    position_noise: float = 0.005
    orientation_noise: float = 0.05
    acceleration: float = 0.5
    angular_acceleration: float = 1.0
    initial_speed: float = 0.5
    initial_angular_speed: float = 1.0
    min_confidence: float = 0.3
    innovation_gate: float = CHI2_3DOF_999
    reacquire_frames: int = 3
    hidden_velocity_time: float = float("inf")
    near_robot_gate: float = 0.0

    def validate(self) -> "TargetFilterConfig":
        """Raises ValueError naming the first setting that makes no sense; returns self."""
        for name in ("position_noise", "orientation_noise", "acceleration", "angular_acceleration",
                     "initial_speed", "initial_angular_speed"):
            if not getattr(self, name) > 0:
                raise ValueError(f"target filter: {name} must be > 0, got {getattr(self, name)}")
        if not 0.0 <= self.min_confidence <= 1.0:
            raise ValueError(f"target filter: min_confidence must be in [0, 1], got {self.min_confidence}")
        if self.innovation_gate < 0:
            raise ValueError(f"target filter: innovation_gate must be >= 0 (0: no gate), got {self.innovation_gate}")
        if not self.hidden_velocity_time > 0:
            raise ValueError(f"target filter: hidden_velocity_time must be > 0 (inf: constant), got "
                             f"{self.hidden_velocity_time}")
        if self.near_robot_gate < 0 or (self.innovation_gate > 0 and self.near_robot_gate > self.innovation_gate):
            raise ValueError(f"target filter: near_robot_gate must be in [0, innovation_gate "
                             f"{self.innovation_gate:g}] (0: off), got {self.near_robot_gate}")
        if self.reacquire_frames < 1:
            raise ValueError(f"target filter: reacquire_frames must be >= 1, got {self.reacquire_frames}")
        return self


def carried(dt: float, rate_time: float) -> tuple[float, float]:
    """(the share of the rate kept after ``dt``, the displacement per unit of the rate over ``dt``)
    of a rate that decays with the e-folding time ``rate_time`` (s; inf: a constant rate)."""
    if not np.isfinite(rate_time):
        return 1.0, dt
    kept = float(np.exp(-dt / rate_time))
    return kept, rate_time * (1.0 - kept)


def constant_velocity_step(x: np.ndarray, P: np.ndarray, dt: float, spectral_density: float,
                           z: np.ndarray | None = None, noise_std: float = 0.0,
                           gate: float = 0.0, rate_time: float = np.inf) -> tuple[np.ndarray, np.ndarray, bool]:
    """One prediction over ``dt`` of the 3-D constant-velocity model (x = [position (3), rate (3)],
    covariance ``P`` 6x6, white-noise acceleration of ``spectral_density``; with a finite
    ``rate_time`` the rate decays towards zero, ``carried``), then, given a measurement ``z`` of
    the position with ``noise_std``, its update unless its normalised innovation exceeds ``gate``
    (> 0). Returns (x, P, whether ``z`` was accepted)."""
    I3 = np.eye(3)
    kept, displacement = carried(dt, rate_time)
    F = np.block([[I3, displacement * I3], [np.zeros((3, 3)), kept * I3]])
    Q = spectral_density ** 2 * np.block([[dt ** 3 / 3 * I3, dt ** 2 / 2 * I3], [dt ** 2 / 2 * I3, dt * I3]])
    x, P = F @ x, F @ P @ F.T + Q
    if z is None:
        return x, P, False
    S = P[:3, :3] + noise_std ** 2 * I3
    innovation = z - x[:3]
    if gate > 0 and innovation @ np.linalg.solve(S, innovation) > gate:
        return x, P, False
    K = P[:, :3] @ np.linalg.inv(S)
    x = x + K @ innovation
    P = (np.eye(6) - K[:, :3] @ np.eye(3, 6)) @ P
    return x, 0.5 * (P + P.T), True


def _rotation_vector(R: RotationMatrix) -> np.ndarray:
    angle_axis = R.ToAngleAxis()
    return angle_axis.axis() * angle_axis.angle()


# The state's layout: the time of the last frame, p, v, the orientation (9, row-major), w, the two
# covariances (36 each), whether the filter has started, rejected frames in a row, the topology,
# whether the last frame was a measurement.
_T, _P, _V, _R, _W = 0, slice(1, 4), slice(4, 7), slice(7, 16), slice(16, 19)
_COV_P, _COV_R = slice(19, 55), slice(55, 91)
_STARTED, _REJECTED, _TOPOLOGY, _MEASURED = 91, 92, 93, 94
STATE_SIZE = 95


class TargetPoseFilter(LeafSystem):
    """Inputs ``X_WT_measured`` (abstract RigidTransform: a frame's target estimate; a NaN
    position: none), ``confidence`` (1: the frame's, in [0, 1]), ``topology`` (1: the grasp's
    index; a change restarts the filter) and, with the config's ``near_robot_gate``,
    ``near_robot_confidence`` (1: the confidence of a frame the robot may hide, its
    ``confidence`` then 0; module docstring). A discrete update every ``period_s`` (offset
    ``offset_s``) filters the frame (module docstring). Outputs, predicted to the context's time
    from the last frame: ``X_WT`` (abstract RigidTransform; before the first accepted frame the
    measured input itself), ``velocity`` (6: angular then translational, world frame, rad/s and
    m/s, Drake's SpatialVelocity order), ``uncertainty`` (2: the position's and the orientation's
    standard deviation, m and rad, the root of the covariance's trace over 3) and ``occluded``
    (1: 1.0 when the last frame was no measurement)."""

    def __init__(self, config: TargetFilterConfig = TargetFilterConfig(), period_s: float = 0.1,
                 offset_s: float = 0.0):
        super().__init__()
        if period_s <= 0 or offset_s < 0:
            raise ValueError(f"period_s must be > 0 and offset_s >= 0, got {period_s}, {offset_s}")
        self._config = config.validate()
        self._measured = self.DeclareAbstractInputPort("X_WT_measured", AbstractValue.Make(RigidTransform()))
        self._confidence = self.DeclareVectorInputPort("confidence", 1)
        self._topology = self.DeclareVectorInputPort("topology", 1)
        self._near_robot = (self.DeclareVectorInputPort("near_robot_confidence", 1) if config.near_robot_gate > 0
                            else None)
        initial = np.zeros(STATE_SIZE)
        initial[_R] = np.eye(3).reshape(-1)
        initial[_TOPOLOGY] = -1.0
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, offset_s, self._update)
        state = {self.xd_ticket(), self.time_ticket()}
        self.DeclareAbstractOutputPort("X_WT", lambda: AbstractValue.Make(RigidTransform()), self._calc_X_WT,
                                       prerequisites_of_calc=state | {self._measured.ticket()})
        self.DeclareVectorOutputPort("velocity", 6, self._calc_velocity, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("uncertainty", 2, self._calc_uncertainty, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("occluded", 1, self._calc_occluded, prerequisites_of_calc=state)

    def _start(self, s: np.ndarray, t: float, X: RigidTransform, topology: float, v=np.zeros(3)) -> None:
        c = self._config
        s[_T], s[_P], s[_V], s[_R], s[_W] = t, X.translation(), v, X.rotation().matrix().reshape(-1), 0.0
        s[_COV_P] = np.diag([c.position_noise ** 2] * 3 + [c.initial_speed ** 2] * 3).reshape(-1)
        s[_COV_R] = np.diag([c.orientation_noise ** 2] * 3 + [c.initial_angular_speed ** 2] * 3).reshape(-1)
        s[_STARTED], s[_REJECTED], s[_TOPOLOGY], s[_MEASURED] = 1.0, 0.0, topology, 1.0

    def _update(self, context: Context, discrete_state: DiscreteValues) -> EventStatus:
        c, t = self._config, context.get_time()
        s = context.get_discrete_state(self._state).get_value().copy()
        X_meas = self._measured.Eval(context)
        confidence = float(self._confidence.Eval(context)[0])
        topology = float(self._topology.Eval(context)[0])
        found = bool(np.all(np.isfinite(X_meas.translation())))
        usable = found and confidence >= max(c.min_confidence, 1e-9)
        near = 0.0 if self._near_robot is None or usable else float(self._near_robot.Eval(context)[0])
        near_robot = found and near >= max(c.min_confidence, 1e-9) and s[_STARTED] == 1.0 and topology == s[_TOPOLOGY]
        if s[_STARTED] == 0.0 or (usable and topology != s[_TOPOLOGY]):
            if usable:  # the first frame, or a new grasp: its target, keeping the hand's velocity
                self._start(s, t, X_meas, topology, s[_V] if s[_STARTED] else np.zeros(3))
                discrete_state.set_value(self._state, s)
            return EventStatus.Succeeded()
        dt = t - s[_T]
        measured = usable or near_robot
        gate = c.innovation_gate if usable else c.near_robot_gate
        scale = 1.0 / np.sqrt(confidence if usable else near) if measured else 1.0
        R = RotationMatrix(s[_R].reshape(3, 3))
        rate_time = np.inf if measured else c.hidden_velocity_time
        x_p, P_p, accepted_p = constant_velocity_step(
            np.concatenate([s[_P], s[_V]]), s[_COV_P].reshape(6, 6), dt, c.acceleration,
            X_meas.translation() if measured else None, c.position_noise * scale, gate, rate_time)
        z_R = _rotation_vector(X_meas.rotation() @ R.inverse()) if measured else None
        x_r, P_r, accepted_r = constant_velocity_step(
            np.concatenate([np.zeros(3), s[_W]]), s[_COV_R].reshape(6, 6), dt, c.angular_acceleration,
            z_R, c.orientation_noise * scale, gate, rate_time)
        outlier = measured and not (accepted_p and accepted_r)
        if outlier and usable and s[_REJECTED] + 1 >= c.reacquire_frames:  # the hand is elsewhere: start again there
            self._start(s, t, X_meas, topology, s[_V])
            discrete_state.set_value(self._state, s)
            return EventStatus.Succeeded()
        s[_REJECTED] = s[_REJECTED] + 1 if outlier and usable else 0.0
        if outlier:  # the prediction alone, for both parts
            x_p, P_p, _ = constant_velocity_step(np.concatenate([s[_P], s[_V]]), s[_COV_P].reshape(6, 6), dt,
                                                 c.acceleration, rate_time=c.hidden_velocity_time)
            x_r, P_r, _ = constant_velocity_step(np.concatenate([np.zeros(3), s[_W]]), s[_COV_R].reshape(6, 6), dt,
                                                 c.angular_acceleration, rate_time=c.hidden_velocity_time)
        s[_T], s[_P], s[_V] = t, x_p[:3], x_p[3:]
        s[_R] = (rotation_from_vector(x_r[:3]) @ R).matrix().reshape(-1)
        s[_W], s[_COV_P], s[_COV_R] = x_r[3:], P_p.reshape(-1), P_r.reshape(-1)
        s[_MEASURED] = float(measured and not outlier)
        discrete_state.set_value(self._state, s)
        return EventStatus.Succeeded()

    def _state_now(self, context: Context):
        """(state, seconds since the last frame) of ``context``."""
        s = context.get_discrete_state(self._state).get_value()
        return s, max(context.get_time() - s[_T], 0.0)

    def _calc_X_WT(self, context: Context, output: AbstractValue) -> None:
        s, dt = self._state_now(context)
        if s[_STARTED] == 0.0:
            output.set_value(self._measured.Eval(context))
            return
        _, displacement = carried(dt, np.inf if s[_MEASURED] else self._config.hidden_velocity_time)
        R = rotation_from_vector(s[_W] * displacement) @ RotationMatrix(s[_R].reshape(3, 3))
        output.set_value(RigidTransform(R, s[_P] + displacement * s[_V]))

    def _calc_velocity(self, context: Context, output: BasicVector) -> None:
        s, dt = self._state_now(context)
        kept, _ = carried(dt, np.inf if s[_MEASURED] else self._config.hidden_velocity_time)
        output.SetFromVector(kept * np.concatenate([s[_W], s[_V]]))

    def _calc_uncertainty(self, context: Context, output: BasicVector) -> None:
        s, dt = self._state_now(context)
        if s[_STARTED] == 0.0:
            output.SetFromVector([np.inf, np.inf])
            return
        stds = []
        for cov, density in ((s[_COV_P], self._config.acceleration), (s[_COV_R], self._config.angular_acceleration)):
            _, P, _ = constant_velocity_step(np.zeros(6), cov.reshape(6, 6), dt, density)
            stds.append(float(np.sqrt(np.trace(P[:3, :3]) / 3.0)))
        output.SetFromVector(stds)

    def _calc_occluded(self, context: Context, output: BasicVector) -> None:
        s, _ = self._state_now(context)
        output.SetAtIndex(0, 1.0 - s[_MEASURED])
