"""How the receiver's hand moves during a trial: a typed config and a seeded, pure path.

``ReceiverMotion`` (the scenario's ``receiver_motion``) names a motion kind and the ranges
its parameters are drawn from (``docs/receiver_motion.md`` gives their sources);
``draw_receiver_path(motion, rng, X_WHand, topology)`` draws one trial's ``ReceiverPath``
from ``rng``: the hand's pose ``X_WHand(t)`` and velocity, and the topology it grasps with
at time ``t`` (s from the trial's start). The hand translates only; its orientation stays
the waiting one. The components, each a function of time added to the waiting position:

- ``reach``: a minimum-jerk reach (Flash & Hogan 1985) from a start near the receiver's
  body to the waiting pose, starting at a random time of the robot's approach; before it
  the hand waits at the start.
- ``drift``: a slow wander of a few centimetres (a C2 cubic spline through random knots,
  Drake's ``PiecewisePolynomial``), from the end of the reach (or the start).
- ``tremor``: physiological tremor, one sinusoid of 8-12 Hz and a tenth of a millimetre or
  less along a random direction.
- ``hesitation``: after the reach the hand pulls back and comes again (two minimum-jerk moves).
- ``regrasp``: during or after the reach the hand re-shapes, in ``reshape_duration`` s, to
  another topology that the object the robot holds affords
  (``hand.topologies.model_affordances``: each model affords one other).

The kinds: ``static`` (none: the hand waits where it is, and nothing is drawn from ``rng``),
``reach``, ``drift`` (drift and tremor), ``hesitate`` (reach and hesitation), ``regrasp``
(reach and regrasp), ``mixed`` (reach, drift and tremor, with a hesitation in the share
``hesitate_share`` of the trials and a regrasp in ``regrasp_share``).
"""


import dataclasses
import typing
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform
from pydrake.trajectories import PiecewisePolynomial, PiecewisePose, PiecewiseQuaternionSlerp

from handover_drake.hand.topologies import get_topology, model_affordances

MOTION_KINDS = ("static", "reach", "drift", "hesitate", "regrasp", "mixed")
KIND_COMPONENTS = {
    "static": (),
    "reach": ("reach",),
    "drift": ("drift", "tremor"),
    "hesitate": ("reach", "hesitation"),
    "regrasp": ("reach", "regrasp"),
    "mixed": ("reach", "drift", "tremor"),
}
PHASES = ("reshape", "pull_back", "come_again", "reach", "before_reach", "drift", "still")  # ReceiverPath.phase_at
PLACEMENT_PERIOD = 0.01  # s: how often a simulation places a moving hand (a 1 m/s reach: 1 cm per piece)
SAMPLE_PERIOD = 0.002  # s: the knots of ``ReceiverPath.as_piecewise_pose`` (10 Hz tremor: 50 per period)


def minimum_jerk(tau):
    """The minimum-jerk profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (Flash & Hogan 1985) and
    its derivative ds/dtau, for tau clipped to [0, 1]: s goes 0 -> 1 with zero velocity and
    acceleration at both ends."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau ** 3 * (10.0 + tau * (-15.0 + 6.0 * tau)), 30.0 * tau ** 2 * (1.0 - tau) ** 2


@dataclass
class ReceiverMotion:
    """The receiver's motion (module docstring): ``kind`` (``MOTION_KINDS``) and the ranges
    [low, high] its trials draw from uniformly (lengths m, times s, frequencies Hz).

    ``reach_start``: when the reach begins (s after the trial starts); ``reach_duration``;
    ``reach_distance``: how far from the waiting pose it starts, along ``reach_from`` (a
    world direction from the waiting hand toward the receiver's body, normalised; the
    robot stands at -x) turned by up to ``reach_spread`` rad. ``drift_amplitude``: the
    largest offset of the drift's knots, one every ``drift_interval`` s. ``tremor_amplitude``
    (peak displacement) and ``tremor_frequency``. ``hesitate_delay``: after the reach's end;
    ``hesitate_retreat``: how far back; ``hesitate_duration``: each of the two moves.
    ``regrasp_delay``: the change of grasp after the reach starts, ``regrasp_duration`` its
    re-shaping. ``hesitate_share`` and
    ``regrasp_share``: the shares of ``mixed`` trials with them. ``horizon``: the time the
    path is drawn for (it holds its end after)."""

    kind: str = "static"
    reach_start: typing.List[float] = field(default_factory=lambda: [0.0, 2.0])
    reach_duration: typing.List[float] = field(default_factory=lambda: [0.5, 1.0])
    reach_distance: typing.List[float] = field(default_factory=lambda: [0.15, 0.30])
    reach_from: typing.List[float] = field(default_factory=lambda: [1.0, 0.0, -0.5])
    reach_spread: float = 0.3
    drift_amplitude: typing.List[float] = field(default_factory=lambda: [0.01, 0.03])
    drift_interval: float = 1.5
    tremor_amplitude: typing.List[float] = field(default_factory=lambda: [1e-5, 1e-4])
    tremor_frequency: typing.List[float] = field(default_factory=lambda: [8.0, 12.0])
    hesitate_delay: typing.List[float] = field(default_factory=lambda: [0.2, 1.5])
    hesitate_retreat: typing.List[float] = field(default_factory=lambda: [0.05, 0.12])
    hesitate_duration: typing.List[float] = field(default_factory=lambda: [0.4, 0.8])
    regrasp_delay: typing.List[float] = field(default_factory=lambda: [0.3, 2.0])
    regrasp_duration: typing.List[float] = field(default_factory=lambda: [0.3, 0.6])
    hesitate_share: float = 0.3
    regrasp_share: float = 0.2
    horizon: float = 15.0

    RANGES = ("reach_start", "reach_duration", "reach_distance", "drift_amplitude", "tremor_amplitude",
              "tremor_frequency", "hesitate_delay", "hesitate_retreat", "hesitate_duration", "regrasp_delay",
              "regrasp_duration")

    def validate(self) -> "ReceiverMotion":
        """Raises ValueError naming the first field that makes no sense; returns self."""
        if self.kind not in MOTION_KINDS:
            raise ValueError(f"receiver_motion: unknown kind {self.kind!r}; expected one of {MOTION_KINDS}")
        for name in self.RANGES:
            value = getattr(self, name)
            if len(value) != 2 or not 0.0 <= value[0] <= value[1]:
                raise ValueError(f"receiver_motion: {name} must be a range [low, high] with 0 <= low <= high, "
                                 f"got {value}")
        if self.reach_duration[0] <= 0 or self.hesitate_duration[0] <= 0:
            raise ValueError("receiver_motion: reach_duration and hesitate_duration must be > 0")
        if len(self.reach_from) != 3 or np.linalg.norm(self.reach_from) == 0:
            raise ValueError(f"receiver_motion: reach_from must be a nonzero 3-vector, got {self.reach_from}")
        for name in ("hesitate_share", "regrasp_share"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"receiver_motion: {name} must be in [0, 1], got {getattr(self, name)}")
        if self.reach_spread < 0 or self.drift_interval <= 0 or self.horizon <= 0:
            raise ValueError("receiver_motion: reach_spread must be >= 0, drift_interval and horizon > 0")
        return self

    def replace(self, **changes) -> "ReceiverMotion":
        return dataclasses.replace(self, **changes).validate()


@dataclass(frozen=True)
class Reach:
    """A minimum-jerk move of the hand from ``offset`` (3, m, from the waiting position) to
    the waiting position, from ``start`` for ``duration`` s."""

    start: float
    duration: float
    offset: np.ndarray

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        s, ds = minimum_jerk((t - self.start) / self.duration)
        return (1.0 - s) * self.offset, -ds / self.duration * self.offset


@dataclass(frozen=True)
class Hesitation:
    """From ``start`` the hand moves ``retreat`` (3, m) back in ``duration`` s (minimum jerk),
    then straight away the same way forward again."""

    start: float
    duration: float
    retreat: np.ndarray

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        tau = (t - self.start) / self.duration
        s_out, ds_out = minimum_jerk(tau)
        s_back, ds_back = minimum_jerk(tau - 1.0)
        return (s_out - s_back) * self.retreat, (ds_out - ds_back) / self.duration * self.retreat


@dataclass(frozen=True)
class Tremor:
    """``amplitude`` (m) * ``direction`` * sin(2 pi ``frequency`` t + ``phase``)."""

    amplitude: float
    frequency: float
    phase: float
    direction: np.ndarray

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        omega = 2.0 * np.pi * self.frequency
        angle = omega * t + self.phase
        return (self.amplitude * np.sin(angle) * self.direction,
                self.amplitude * omega * np.cos(angle) * self.direction)


@dataclass(frozen=True)
class Drift:
    """A 3-D cubic spline ``spline`` (``PiecewisePolynomial``, zero at its start) from ``start``,
    held at its ends."""

    start: float
    spline: PiecewisePolynomial

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        s = min(max(t - self.start, 0.0), self.spline.end_time())
        inside = 0.0 < t - self.start < self.spline.end_time()
        velocity = self.spline.EvalDerivative(s, 1)[:, 0] if inside else np.zeros(3)
        return self.spline.value(s)[:, 0], velocity


@dataclass(frozen=True)
class ReceiverPath:
    """One trial's motion of the receiver's hand: ``X_WHand(t)`` (the waiting pose
    ``X_WWait`` moved by the sum of the ``components``' offsets), ``velocity(t)`` (m/s,
    world), ``topology_at(t)`` (``grasps``: (time, topology) from time 0, in order; the hand
    re-shapes to each for ``reshape_duration`` s from its time: ``reshape_fraction(t)``,
    ``posture_at(t, ...)``),
    ``phase_at(t)`` (what the hand is doing), ``is_static``;
    ``as_piecewise_pose()`` the pose as a Drake ``PiecewisePose``."""

    kind: str
    X_WWait: RigidTransform
    components: tuple = ()
    grasps: tuple = ()
    horizon: float = 15.0
    reshape_duration: float = 0.0

    @property
    def is_static(self) -> bool:
        return not self.components and len(self.grasps) <= 1

    def offset(self, t: float) -> np.ndarray:
        """The hand's position at ``t`` minus its waiting position (3, m, world)."""
        return self._state(t)[0]

    def velocity(self, t: float) -> np.ndarray:
        """The hand's translational velocity at ``t`` (3, m/s, world)."""
        return self._state(t)[1]

    def X_WHand(self, t: float) -> RigidTransform:
        return RigidTransform(self.X_WWait.rotation(), self.X_WWait.translation() + self.offset(t))

    def topology_at(self, t: float) -> str:
        current = self.grasps[0][1]
        for time, topology in self.grasps:
            if t >= time:
                current = topology
        return current

    def reshape_fraction(self, t: float) -> float:
        """How far the hand has re-shaped to its last grasp at ``t``: 0 before the change, a
        minimum-jerk rise over ``reshape_duration``, 1 after (0 for a path that keeps its grasp)."""
        if len(self.grasps) < 2 or t < self.grasps[-1][0]:
            return 0.0
        if self.reshape_duration <= 0:
            return 1.0
        return float(minimum_jerk((t - self.grasps[-1][0]) / self.reshape_duration)[0])

    def posture_at(self, t: float, waiting, new_waiting) -> np.ndarray:
        """The hand's joints at ``t`` on its way from ``waiting`` to its last grasp's
        ``new_waiting`` posture: the two blended by ``reshape_fraction(t)``."""
        fraction = self.reshape_fraction(t)
        return (1.0 - fraction) * np.asarray(waiting, dtype=float) + fraction * np.asarray(new_waiting, dtype=float)

    def phase_at(self, t: float) -> str:
        """What the hand is doing at ``t`` (one of ``PHASES``, the first that applies): re-shaping
        to its new grasp (``reshape``), a hesitation's ``pull_back`` or ``come_again``, the
        ``reach``, waiting ``before_reach``, else ``drift`` where the path drifts, ``still`` otherwise."""
        if len(self.grasps) > 1 and 0.0 < self.reshape_fraction(t) < 1.0:
            return "reshape"
        for component in self.components:
            if isinstance(component, Hesitation) and component.start <= t < component.start + 2 * component.duration:
                return "pull_back" if t < component.start + component.duration else "come_again"
        for component in self.components:
            if isinstance(component, Reach) and t < component.start + component.duration:
                return "reach" if t >= component.start else "before_reach"
        return "drift" if any(isinstance(component, Drift) for component in self.components) else "still"

    def as_piecewise_pose(self, sample_period: float = SAMPLE_PERIOD) -> PiecewisePose:
        """The pose over [0, ``horizon``] as a ``PiecewisePose``: the position a cubic Hermite
        spline through samples of ``offset`` and ``velocity`` every ``sample_period`` s, the
        orientation the waiting one."""
        times = np.linspace(0.0, self.horizon, int(round(self.horizon / sample_period)) + 1)
        states = [self._state(t) for t in times]
        p_W = self.X_WWait.translation()[:, None] + np.array([p for p, _ in states]).T
        position = PiecewisePolynomial.CubicHermite(times, p_W, np.array([v for _, v in states]).T)
        orientation = PiecewiseQuaternionSlerp(times, [self.X_WWait.rotation()] * len(times))  # same breaks
        return PiecewisePose(position, orientation)

    def _state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        t = min(max(float(t), 0.0), self.horizon)
        p, v = np.zeros(3), np.zeros(3)
        for component in self.components:
            dp, dv = component(t)
            p += dp
            v += dv
        return p, v


def _uniform(rng: np.random.Generator, bounds) -> float:
    return float(rng.uniform(bounds[0], bounds[1]))


def _unit(vector) -> np.ndarray:
    vector = np.asarray(vector, dtype=float)
    return vector / np.linalg.norm(vector)


def _turned(direction: np.ndarray, rng: np.random.Generator, spread: float) -> np.ndarray:
    """``direction`` turned by an angle U(0, spread) about a random axis perpendicular to it."""
    axis = np.cross(direction, rng.normal(size=3))
    axis = _unit(axis) if np.linalg.norm(axis) > 1e-9 else _unit(np.cross(direction, [0.0, 0.0, 1.0]))
    angle = rng.uniform(0.0, spread)
    return direction * np.cos(angle) + np.cross(axis, direction) * np.sin(angle)


def regrasp_topology(topology: str, rng: np.random.Generator) -> str:
    """Another topology to change to from ``topology``: one that the object the robot hands
    over in it (its ``object_name``) affords (``hand.topologies.model_affordances``)."""
    others = [t for t in model_affordances(get_topology(topology).object_name) if t != topology]
    return str(others[rng.integers(len(others))])


def _drift(motion: ReceiverMotion, rng: np.random.Generator, start: float) -> Drift:
    amplitude = _uniform(rng, motion.drift_amplitude)
    knots = max(2, int(np.ceil((motion.horizon - start) / motion.drift_interval)) + 1)
    times = motion.drift_interval * np.arange(knots)
    offsets = np.array([_unit(rng.normal(size=3)) * amplitude * rng.uniform() ** (1 / 3) for _ in times]).T
    offsets[:, 0] = 0.0
    spline = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(times, offsets, np.zeros(3), np.zeros(3))
    return Drift(start, spline)


def draw_receiver_path(motion: ReceiverMotion, rng: np.random.Generator, X_WHand: RigidTransform,
                       topology: str) -> ReceiverPath:
    """One trial's ``ReceiverPath`` of ``motion`` for a hand waiting at ``X_WHand`` with
    ``topology``, drawn from ``rng`` (a ``static`` motion draws nothing)."""
    motion.validate()
    wanted = set(KIND_COMPONENTS[motion.kind])
    if motion.kind == "mixed":
        if rng.random() < motion.hesitate_share:
            wanted.add("hesitation")
        if rng.random() < motion.regrasp_share:
            wanted.add("regrasp")
    components, grasps, reach_end, reshape = [], [(0.0, topology)], 0.0, 0.0
    if "reach" in wanted:
        start, duration = _uniform(rng, motion.reach_start), _uniform(rng, motion.reach_duration)
        direction = _turned(_unit(motion.reach_from), rng, motion.reach_spread)
        reach = Reach(start, duration, _uniform(rng, motion.reach_distance) * direction)
        components.append(reach)
        reach_end = start + duration
        if "hesitation" in wanted:
            retreat = _uniform(rng, motion.hesitate_retreat) * direction
            components.append(Hesitation(reach_end + _uniform(rng, motion.hesitate_delay),
                                         _uniform(rng, motion.hesitate_duration), retreat))
        if "regrasp" in wanted:
            grasps.append((start + _uniform(rng, motion.regrasp_delay), regrasp_topology(topology, rng)))
            reshape = _uniform(rng, motion.regrasp_duration)
    if "drift" in wanted:
        components.append(_drift(motion, rng, reach_end))
    if "tremor" in wanted:
        components.append(Tremor(_uniform(rng, motion.tremor_amplitude), _uniform(rng, motion.tremor_frequency),
                                 float(rng.uniform(0.0, 2.0 * np.pi)), _unit(rng.normal(size=3))))
    return ReceiverPath(motion.kind, X_WHand, tuple(components), tuple(grasps), motion.horizon, reshape)
