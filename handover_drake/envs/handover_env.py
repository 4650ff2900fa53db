"""``HandoverEnv``: the Gymnasium env of the handover (id ``HandoverDrake-v0``).

A thin ``gymnasium.Env`` of our own around the station rather than
``pydrake.gym.DrakeGymEnv``, because (1) each topology hands over a different object,
so each needs its own plant and Diagram (DrakeGymEnv holds one simulator), and the
env keeps one station per topology, built on first use (~0.4 s) and re-posed per
reset through the context; (2) the kinematic fidelity runs no Simulator at all;
(3) DrakeGymEnv 1.51 ignores ``info_handler`` and reports time limits as
``terminated``, while we need ``info`` filled and timeouts ``truncated``.

Spaces: action Box(-1, 1, (6,)) (``systems.twist_command``: 1 cm and 0.05 rad per
0.1 s step, in the target frame T, the translation slowing within 3 cm of the target);
observation Box(7) (``systems.handover_observation``: p_TO, rotation vector of R_TO in
T, |p_TO|). Reward: paper eq. 2
(``systems.handover_reward``: alpha 0.5, d in units of 10 cm and angles in units of
0.5 rad by default; ``distance_scale=1, angle_scale=1`` is the paper's literal reading).

Fidelities: ``"kinematic"`` (``envs.kinematic``: differential IK and SceneGraph
contact queries, for training) and ``"dynamic"`` (``envs.dynamic``: the station's
MultibodyPlant with contact dynamics, for evaluation).

Reset draws from the env's seed a topology (from ``topologies``), a posture variant
of the receiver (a person's habit plus noise), its object (the station of the
topology) and the Sawyer's start joints; the target is estimated from the receiver's
keypoints (``envs.receiver_target``: eq. 1, moved out of the keypoints' hand). A
start touching the human hand is redrawn. With ``receiver_clearance`` (m) set, so is a
receiver with no room for the object: one whose estimated target, the object placed
exactly there, leaves no more than that between the object and the hand
(``contacts.object_clearance``, the hand's true geometry; ``benchmarks/target_clearance.py``
counts 2.2 % of the evaluation's receivers touching at 0 m). A training option: the
default None keeps every draw, and the evaluation always does.

``info``: ``distance`` (m), ``orientation_error`` (h, l, k rad), ``contact_count``
(now), ``contacts_so_far``, ``topology``, ``reached`` (ever within the tolerances),
``solver_failure``, ``is_success`` (status SUCCESS, for SB3's success rate) and ``status``: IN_PROGRESS while running; SUCCESS when the object
is within the tolerances (15 mm, 0.1 rad per axis) with no contact so far;
FAILURE_HUMAN_CONTACT once the robot or the object has touched the hand (it stays);
FAILURE_TIMEOUT at the step limit otherwise; FAILURE_SOLVER when the simulation
failed (the episode is then truncated, never a crash). FAILURE_OBJECT_DROP is given
by the evaluation's closing check (``evaluate``), after an episode.

Episodes end ``terminated`` on SUCCESS only when ``terminate_on_success`` (the
evaluation sets it); for training it is False by default, because eq. 2 is positive
everywhere: ending an episode at the target would cut off the reward that staying
there earns, and PPO would learn to hover outside the tolerance. With
``terminate_on_contact`` an episode also ends ``terminated`` at the first touch of the
human hand (FAILURE_HUMAN_CONTACT is then a terminal state, as in the evaluation,
where a touch ends the trial): the policy loses the rest of the episode's reward, a far
stronger signal than eq. 2's ``-alpha * n_c`` for the one step of the touch. Timeouts
(``max_episode_steps``, the same number as at registration) are ``truncated``.
"""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from handover_drake.envs.dynamic import DynamicHandover
from handover_drake.envs.episodes import DEFAULT_START_NOISE, sample_episode
from handover_drake.envs.kinematic import DEFAULT_RESPONSE, KinematicHandover
from handover_drake.envs.receiver_target import TARGET_SOURCES
from handover_drake.envs.registration import MAX_EPISODE_STEPS
from handover_drake.grasp.topologies import TOPOLOGIES
from handover_drake.pose_error import relative_pose, vector_length, within_tolerances
from handover_drake.scenario import LoadScenario
from handover_drake.station import MakeHandoverStation
from handover_drake.systems.clearance_shield import ClearanceShield
from handover_drake.systems.handover_observation import (
    OBSERVATION_HIGH,
    OBSERVATION_LOW,
    observation_of_relative_pose,
)
from handover_drake.systems.handover_reward import (
    DEFAULT_ALPHA,
    DEFAULT_ANGLE_SCALE,
    DEFAULT_DISTANCE_SCALE,
    RewardWeights,
    handover_reward,
)
from handover_drake.systems.twist_command import ACTION_SIZE, TwistScales

FIDELITIES = ("kinematic", "dynamic")
START_ATTEMPTS = 20
STATUSES = ("IN_PROGRESS", "SUCCESS", "FAILURE_HUMAN_CONTACT", "FAILURE_OBJECT_DROP", "FAILURE_TIMEOUT",
            "FAILURE_SOLVER")


class HandoverEnv(gym.Env):
    """See the module docstring. Keyword arguments: ``fidelity`` ("kinematic" |
    "dynamic"), ``topologies`` (codes to draw from), ``alpha``, ``distance_scale``,
    ``angle_scale`` (eq. 2: see ``systems.handover_reward``),
    ``max_episode_steps``, ``terminate_on_success``, ``terminate_on_contact``, ``target_source`` ("keypoints" |
    "station"), ``start_noise`` (rad), ``near_start_fraction`` (the share of training
    episodes that start near the target, kinematic only: a curriculum that lets PPO see
    the target's reward before it has learned the way in), ``arm_response`` (kinematic
    only: the share of the way to the commanded pose the arm covers per step,
    ``envs.kinematic``), ``receiver_clearance`` (m or None: see the module docstring),
    ``translation_scale`` (m), ``rotation_scale``
    (rad), ``slowdown_radius`` (m: the translation slows within it, 0 turns it off;
    ``systems.twist_command``), ``shield_margin`` (m or None: the clearance shield's margin,
    ``systems.clearance_shield``; None, the default, turns it off), ``scenario_name`` (a named station scenario, e.g. "hydroelastic"),
    ``scenario_text`` (inline YAML over it), ``meshcat`` (dynamic only)."""

    metadata = {"render_modes": []}

    def __init__(self, fidelity: str = "kinematic", topologies=TOPOLOGIES, alpha: float = DEFAULT_ALPHA,
                 max_episode_steps: int = MAX_EPISODE_STEPS, terminate_on_success: bool = False,
                 terminate_on_contact: bool = False,
                 target_source: str = "keypoints", start_noise: float = DEFAULT_START_NOISE,
                 translation_scale: float = 0.01, rotation_scale: float = 0.05,
                 scenario_name: str | None = None, scenario_text: str = "{}", meshcat=None,
                 distance_scale: float = DEFAULT_DISTANCE_SCALE, angle_scale: float = DEFAULT_ANGLE_SCALE,
                 near_start_fraction: float = 0.0, arm_response: float = DEFAULT_RESPONSE,
                 receiver_clearance: float | None = None, slowdown_radius: float = TwistScales.slowdown_radius,
                 shield_margin: float | None = None):
        super().__init__()
        if fidelity not in FIDELITIES:
            raise ValueError(f"unknown fidelity {fidelity!r}; expected one of {FIDELITIES}")
        topologies = (topologies,) if isinstance(topologies, str) else tuple(topologies)
        unknown = [t for t in topologies if t not in TOPOLOGIES]
        if not topologies or unknown:
            raise ValueError(f"unknown topologies {unknown or topologies!r}; expected codes of {TOPOLOGIES}")
        if target_source not in TARGET_SOURCES:
            raise ValueError(f"unknown target source {target_source!r}; expected one of {TARGET_SOURCES}")
        if max_episode_steps < 1 or start_noise < 0 or not 0.0 <= near_start_fraction <= 1.0:
            raise ValueError("start_noise must be >= 0, max_episode_steps >= 1 and near_start_fraction in [0, 1]")
        if near_start_fraction and fidelity != "kinematic":
            raise ValueError("near_start_fraction (a training curriculum) needs the kinematic fidelity")
        self.fidelity = fidelity
        self.topologies = topologies
        self.reward_weights = RewardWeights(float(alpha), float(distance_scale), float(angle_scale))
        self.max_episode_steps = int(max_episode_steps)
        self.terminate_on_success = bool(terminate_on_success)
        self.terminate_on_contact = bool(terminate_on_contact)
        self.target_source = target_source
        self.start_noise = float(start_noise)
        self.near_start_fraction = float(near_start_fraction)
        if not 0.0 < arm_response <= 1.0:
            raise ValueError(f"arm_response must be in (0, 1], got {arm_response}")
        self.arm_response = float(arm_response)
        self.receiver_clearance = None if receiver_clearance is None else float(receiver_clearance)
        self.scales = TwistScales(translation_scale, rotation_scale, slowdown_radius=slowdown_radius)
        self.shield = None if shield_margin is None else ClearanceShield(margin=float(shield_margin))
        self._scenario = LoadScenario(scenario_name=scenario_name, scenario_text=scenario_text)
        self._meshcat = meshcat
        self._backends: dict = {}
        self.backend = None
        self.episode = None
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_SIZE,), dtype=np.float32)
        self.observation_space = spaces.Box(OBSERVATION_LOW, OBSERVATION_HIGH, dtype=np.float32)

    def backend_for(self, topology: str):
        """The (cached) station backend of ``topology``."""
        if topology not in self._backends:
            scenario = self._scenario.replace(topology=topology,
                                              target_from_keypoints=self.target_source == "station")
            if self.fidelity == "kinematic":
                self._backends[topology] = KinematicHandover(MakeHandoverStation(scenario), self.scales,
                                                             self.arm_response, self.shield)
            else:
                # One context serves every episode, and a plant's sampled output ports keep
                # the last step's contact results through SetDefaultContext and Initialize:
                # the next episode would start "touching". Unsampled ports report the
                # contacts of the current state.
                plant_config = copy.copy(scenario.plant_config)
                plant_config.use_sampled_output_ports = False
                scenario = scenario.replace(plant_config=plant_config)
                self._backends[topology] = DynamicHandover(MakeHandoverStation(scenario, self._meshcat),
                                                           self.scales, self.reward_weights, self.shield)
        return self._backends[topology]

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        for _ in range(START_ATTEMPTS):
            self.episode = sample_episode(self.np_random, self.topologies, self.start_noise,
                                          self.near_start_fraction)
            self.backend = self.backend_for(self.episode.topology)
            self.backend.reset(self.episode, self.target_source)
            if self.backend.contact_count() == 0 and self._receiver_has_room():
                break
        self._steps = 0
        self._contacts_so_far = 0
        self._reached = False
        self._status = "IN_PROGRESS"
        observation, info, _ = self._evaluate(solver_failure=False)
        return observation, info

    def _receiver_has_room(self) -> bool:
        return (self.receiver_clearance is None
                or self.backend.object_clearance(self.backend.X_WT) > self.receiver_clearance)

    def step(self, action):
        if self.backend is None:
            raise RuntimeError("HandoverEnv.step called before reset")
        self._steps += 1
        solver_failure = False
        try:
            self.backend.step(action)
        except RuntimeError:
            solver_failure = True
        observation, info, reward = self._evaluate(solver_failure)
        terminated = ((self._status == "SUCCESS" and self.terminate_on_success)
                      or (self._status == "FAILURE_HUMAN_CONTACT" and self.terminate_on_contact))
        truncated = solver_failure or (not terminated and self._steps >= self.max_episode_steps)
        if truncated and not solver_failure and self._status == "IN_PROGRESS":
            self._status = info["status"] = "FAILURE_TIMEOUT"
        return observation, reward, terminated, truncated, info

    def _evaluate(self, solver_failure: bool):
        # pose_error's distance and orientation error, and the observation, from one relative pose.
        p_TO, orientation_error = relative_pose(self.backend.X_WO, self.backend.X_WT)
        distance = vector_length(p_TO)
        contact_count = 0 if solver_failure else self.backend.contact_count()
        self._contacts_so_far += contact_count
        reached = within_tolerances(distance, orientation_error)
        self._reached |= reached
        if solver_failure:
            self._status = "FAILURE_SOLVER"
        elif self._contacts_so_far > 0:
            self._status = "FAILURE_HUMAN_CONTACT"
        else:
            self._status = "SUCCESS" if reached else "IN_PROGRESS"
        info = {
            "distance": float(distance),
            "orientation_error": np.asarray(orientation_error, dtype=float),
            "contact_count": int(contact_count),
            "contacts_so_far": int(self._contacts_so_far),
            "topology": self.episode.topology,
            "reached": self._reached,
            "solver_failure": solver_failure,
            "status": self._status,
            "is_success": self._status == "SUCCESS",  # stable-baselines3's success-rate key
        }
        reward = handover_reward(distance, orientation_error, contact_count, self.reward_weights)
        return observation_of_relative_pose(p_TO, orientation_error, distance), info, reward
