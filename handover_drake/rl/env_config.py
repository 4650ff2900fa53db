"""``HandoverEnvConfig``: the typed configuration of ``HandoverDrake-v0``.

A dataclass read through Drake's ``yaml_load_typed`` (as the station's ``Scenario``), so
that a YAML mapping with an unknown key or a value of the wrong type is an error naming
it; ``HandoverEnv(**fields)`` and ``gym.make("HandoverDrake-v0", **fields)`` take the
same fields as keywords. The episode's step limit is gymnasium's ``TimeLimit``
(``max_episode_steps`` of ``gym.make``, 100 by default), not a field here.
"""


import dataclasses
import typing

from handover_drake.control.handover_observation import OBSERVATIONS
from handover_drake.control.handover_reward import (
    DEFAULT_ALPHA,
    DEFAULT_ANGLE_SCALE,
    DEFAULT_DISTANCE_SCALE,
)
from handover_drake.control.twist_command import TwistScales
from handover_drake.hand.receiver_motion import MOTION_KINDS
from handover_drake.hand.receivers import receiver_name
from handover_drake.hand.topologies import TOPOLOGIES
from handover_drake.rl.envs.episodes import DEFAULT_START_NOISE
from handover_drake.rl.envs.kinematic import DEFAULT_RESPONSE
from handover_drake.station.receiver_target import TARGET_SOURCES
from handover_drake.tuning import REGRASP_WAY_IN

FIDELITIES = ("kinematic", "dynamic")
# The dynamic fidelity's station scenario where the config names none: hydroelastic contact
# (the closing hand holds its objects more reliably with it) at the 10 ms SAP step of the
# approach, the closing and the hold at 2 ms (rl.envs.dynamic.HOLD_TIME_STEP);
# benchmarks/dynamic_fidelity.py compares it with the 2 ms `hydroelastic` on the same trials.
DYNAMIC_SCENARIO = "fast_hydroelastic"


@dataclasses.dataclass
class HandoverEnvConfig:
    """The env's fields (lengths in m, angles in rad).

    ``fidelity``: "kinematic" (differential IK and contact queries, for training) or
    "dynamic" (the station's contact dynamics, for evaluation). ``topologies``: the codes
    episodes draw from. ``alpha``, ``distance_scale``, ``angle_scale``: eq. 2
    (``control.handover_reward``). ``terminate_on_success`` / ``terminate_on_contact``: end
    the episode ``terminated`` at the target / at the first touch of the hand.
    ``target_source``: "keypoints" (eq. 1 with the episode's true topology) or "station"
    (the station's own classifier chain). ``start_noise``: half-width of the noise on each
    Sawyer start joint. ``near_start_fraction``: the share of episodes starting in front of
    the hand (a training curriculum, kinematic only). ``arm_response``: the share of the
    way to its command the kinematic arm covers per step. ``receiver_clearance``: redraw
    receivers whose target leaves the object no more room than this (None: keep all).
    ``touch_margin``: count the hand as touched where the AR10 or the object comes within
    this distance of it, not only where they penetrate (a training option teaching the
    policy to keep clear; kinematic only, below ``receiver_clearance``; None: off).
    ``translation_scale``, ``rotation_scale``, ``slowdown_radius``, ``follow_target`` (carry
    the command with the target's velocity, a feed-forward for a moving receiver): the twist
    (``control.twist_command``). ``shield_margin``: the clearance shield's margin (None:
    off; ``control.clearance_shield``). ``scenario_name`` / ``scenario_text``: the station's
    named scenario (None: the station's default in the kinematic fidelity,
    ``DYNAMIC_SCENARIO`` in the dynamic one) and inline YAML over it. ``motion``: the
    receiver's motion kind (``hand.receiver_motion.MOTION_KINDS``) over the scenario's
    ``receiver_motion.kind`` (None: the scenario's). ``motion_mix``: kinds each episode draws
    its motion from, uniformly, after the still trial's draws (a training option over
    ``motion``; empty: ``motion`` alone). ``observation``: the observation's version
    (``control.handover_observation.OBSERVATIONS``; "pose", the paper's 7-D, or
    "pose_velocity", with the target's velocity). ``receiver``: the receiver hand
    (``hand.receivers``: a name or a short name; None: the scenario's). ``regrasp_way_in``:
    where a moving receiver changes grasp, how far back the held object goes, on the clearest
    way in, before the new grasp's target (``rl.envs.moving_receiver``; 0: straight in).
    """

    fidelity: str = "kinematic"
    topologies: typing.List[str] = dataclasses.field(default_factory=lambda: list(TOPOLOGIES))
    alpha: float = DEFAULT_ALPHA
    distance_scale: float = DEFAULT_DISTANCE_SCALE
    angle_scale: float = DEFAULT_ANGLE_SCALE
    terminate_on_success: bool = False
    terminate_on_contact: bool = False
    target_source: str = "keypoints"
    start_noise: float = DEFAULT_START_NOISE
    near_start_fraction: float = 0.0
    arm_response: float = DEFAULT_RESPONSE
    receiver_clearance: typing.Optional[float] = None
    touch_margin: typing.Optional[float] = None
    translation_scale: float = TwistScales.translation
    rotation_scale: float = TwistScales.rotation
    slowdown_radius: float = TwistScales.slowdown_radius
    follow_target: bool = False
    shield_margin: typing.Optional[float] = None
    scenario_name: typing.Optional[str] = None
    scenario_text: str = "{}"
    motion: typing.Optional[str] = None
    motion_mix: typing.List[str] = dataclasses.field(default_factory=list)
    observation: str = "pose"
    receiver: typing.Optional[str] = None
    regrasp_way_in: float = REGRASP_WAY_IN

    def validated(self) -> "HandoverEnvConfig":
        """``self``, or ValueError naming the first bad field."""
        if self.fidelity not in FIDELITIES:
            raise ValueError(f"unknown fidelity {self.fidelity!r}; expected one of {FIDELITIES}")
        self.topologies = [self.topologies] if isinstance(self.topologies, str) else list(self.topologies)
        unknown = [t for t in self.topologies if t not in TOPOLOGIES]
        if not self.topologies or unknown:
            raise ValueError(f"unknown topologies {unknown or self.topologies!r}; expected codes of {TOPOLOGIES}")
        if self.target_source not in TARGET_SOURCES:
            raise ValueError(f"unknown target source {self.target_source!r}; expected one of {TARGET_SOURCES}")
        if self.start_noise < 0 or not 0.0 <= self.near_start_fraction <= 1.0:
            raise ValueError("start_noise must be >= 0 and near_start_fraction in [0, 1]")
        if self.near_start_fraction and self.fidelity != "kinematic":
            raise ValueError("near_start_fraction (a training curriculum) needs the kinematic fidelity")
        if self.touch_margin is not None:
            if self.fidelity != "kinematic" or self.touch_margin <= 0:
                raise ValueError(f"touch_margin (a training option) needs the kinematic fidelity and a positive "
                                 f"margin, got {self.touch_margin} in the {self.fidelity} fidelity")
            if self.receiver_clearance is None or self.receiver_clearance <= self.touch_margin:
                raise ValueError(f"touch_margin {self.touch_margin} needs a receiver_clearance above it (got "
                                 f"{self.receiver_clearance}): a target with less room would count as touching")
        if self.receiver is not None:
            self.receiver = receiver_name(self.receiver)
        if not 0.0 < self.arm_response <= 1.0:
            raise ValueError(f"arm_response must be in (0, 1], got {self.arm_response}")
        if self.motion is not None and self.motion not in MOTION_KINDS:
            raise ValueError(f"unknown motion {self.motion!r}; expected one of {MOTION_KINDS}")
        self.motion_mix = list(self.motion_mix)
        if not set(self.motion_mix) <= set(MOTION_KINDS):
            raise ValueError(f"unknown motion_mix kinds {sorted(set(self.motion_mix) - set(MOTION_KINDS))}; "
                             f"expected kinds of {MOTION_KINDS}")
        if self.regrasp_way_in < 0:
            raise ValueError(f"regrasp_way_in must be >= 0 (m), got {self.regrasp_way_in}")
        if self.observation not in OBSERVATIONS:
            raise ValueError(f"unknown observation {self.observation!r}; expected one of {OBSERVATIONS}")
        return self

    def twist_scales(self) -> TwistScales:
        """The twist command's scales of these fields (``translation_scale``, ``rotation_scale``,
        ``slowdown_radius``, ``follow_target``)."""
        return TwistScales(self.translation_scale, self.rotation_scale, slowdown_radius=self.slowdown_radius,
                           follow_target=self.follow_target)

    def replace(self, **changes) -> "HandoverEnvConfig":
        """A copy with ``changes`` (field names; TypeError naming an unknown one)."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)
