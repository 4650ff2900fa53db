"""``HandoverEnv``: the Gymnasium env of the handover (id ``HandoverDrake-v0``).

A thin ``gymnasium.Env`` of our own around the station rather than
``pydrake.gym.DrakeGymEnv``, because (1) each topology hands over a different object,
so each needs its own plant and Diagram (DrakeGymEnv holds one simulator), and the
env keeps one station per topology, built on first use (~0.4 s) and re-posed per
reset through the context; (2) the kinematic fidelity runs no Simulator at all;
(3) DrakeGymEnv 1.51 ignores ``info_handler`` and reports time limits as
``terminated``, while we need ``info`` filled and timeouts ``truncated``.

Spaces: action Box(-1, 1, (6,)) (``control.twist_command``: 1 cm and 0.05 rad per
0.1 s step, in the target frame T, the translation slowing within 3 cm of the target);
observation Box(7) (``control.handover_observation``: p_TO, rotation vector of R_TO in
T, |p_TO|). Reward: paper eq. 2 (``control.handover_reward``). Configuration:
``rl.env_config.HandoverEnvConfig``.

Fidelities: ``"kinematic"`` (``rl.envs.kinematic``: differential IK and SceneGraph
contact queries, for training) and ``"dynamic"`` (``rl.envs.dynamic``: the station's
MultibodyPlant with contact dynamics, for evaluation).

Reset draws from the env's seed a topology, a posture variant of the receiver (a
person's habit plus noise), its object (the station of the topology) and the Sawyer's
start joints; the target is estimated from the receiver's keypoints
(``station.receiver_target``). A start touching the human hand is redrawn, and with
``receiver_clearance`` so is a receiver whose target leaves the object no room (a
training option: the evaluation keeps every draw).

With a moving receiver (``motion``, or the scenario's ``receiver_motion``) the reset then
draws the receiver's path (``hand.receiver_motion``) from the same seed, after the still
trial's draws, so a seed gives the same receiver, posture and start whatever the motion
(with ``motion_mix``, a training option, the episode's kind is drawn first);
the backend moves the hand and the target on it (``path``; ``regrasp``: the
topology, waiting and closed posture it changes to, or None).
The observation ``pose_velocity`` adds the target's velocity (``config.observation``).

``close_and_hold`` runs the closing check of a dynamic episode (``trials.closing``).

``info``: ``distance`` (m), ``orientation_error`` (h, l, k rad), ``contact_count``
(now), ``contacts_so_far``, ``topology``, ``reached`` (ever within the tolerances),
``solver_failure``, ``target_speed`` (m/s: how fast the target moves with the receiver's
hand; 0 for a still one), ``status`` (``trials.outcome.classify`` of the state now;
FAILURE_TIMEOUT where ``TimeoutStatus``, after ``gym.make``'s ``TimeLimit``, sees an
unfinished episode truncated) and ``is_success`` (SB3's success-rate key). A failed simulation truncates the episode, never a crash.

Episodes end ``terminated`` at SUCCESS only with ``terminate_on_success`` (the
evaluation): eq. 2 is positive everywhere, and ending a training episode at the target
would cut off the reward that staying there earns. With ``terminate_on_contact`` an
episode ends ``terminated`` at the first touch of the hand, as an evaluation trial
does. The step limit is gymnasium's ``TimeLimit`` (``gym.make``; its ``truncated``).
"""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from handover_drake.control.clearance_shield import ClearanceShield
from handover_drake.control.handover_observation import (
    observation_bounds,
    observation_of_relative_pose,
    with_target_velocity,
)
from handover_drake.control.handover_reward import (
    RewardWeights,
    handover_reward,
)
from handover_drake.control.twist_command import ACTION_SIZE
from handover_drake.geometry import relative_pose, vector_length, within_tolerances
from handover_drake.hand.receiver_motion import draw_receiver_path
from handover_drake.hand.receivers import get_receiver
from handover_drake.rl.env_config import DYNAMIC_SCENARIO, HandoverEnvConfig
from handover_drake.rl.envs.dynamic import DynamicHandover
from handover_drake.rl.envs.episodes import sample_episode
from handover_drake.rl.envs.kinematic import KinematicHandover
from handover_drake.station.builder import MakeHandoverStation
from handover_drake.station.scenario import LoadScenario
from handover_drake.trials.closing import Hold, TrialTiming
from handover_drake.trials.outcome import Status, classify

START_ATTEMPTS = 20


class HandoverEnv(gym.Env):
    """See the module docstring. Keywords: the fields of ``rl.env_config.HandoverEnvConfig``
    (or ``config``, one such object, which they override), and ``meshcat`` (dynamic only)."""

    metadata = {"render_modes": []}

    def __init__(self, config: HandoverEnvConfig | None = None, meshcat=None, **fields):
        super().__init__()
        try:
            config = (config or HandoverEnvConfig()).replace(**fields)
        except TypeError as error:
            raise TypeError(f"HandoverEnv: {error}") from None
        self.config = config.validated()
        self.fidelity = config.fidelity
        self.topologies = tuple(config.topologies)
        self.reward_weights = RewardWeights(float(config.alpha), float(config.distance_scale),
                                            float(config.angle_scale))
        self.scales = config.twist_scales()
        self.shield = None if config.shield_margin is None else ClearanceShield(margin=float(config.shield_margin))
        scenario_name = config.scenario_name
        if scenario_name is None and config.fidelity == "dynamic":
            scenario_name = DYNAMIC_SCENARIO
        self._scenario = LoadScenario(scenario_name=scenario_name, scenario_text=config.scenario_text)
        if config.receiver is not None:
            self._scenario = self._scenario.replace(receiver=config.receiver)
        motion = self._scenario.receiver_motion
        self.motion = motion if config.motion is None else motion.replace(kind=config.motion)
        self.path = self.regrasp = None
        self._meshcat = meshcat
        self._backends: dict = {}
        self.backend = None
        self.episode = None
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_SIZE,), dtype=np.float32)
        self.observation_space = spaces.Box(*observation_bounds(config.observation), dtype=np.float32)

    def backend_for(self, topology: str):
        """The (cached) station backend of ``topology``."""
        if topology not in self._backends:
            scenario = self._scenario.replace(topology=topology,
                                              target_from_keypoints=self.config.target_source == "station")
            if self.fidelity == "kinematic":
                self._backends[topology] = KinematicHandover(MakeHandoverStation(scenario), self.scales,
                                                             self.config.arm_response, self.shield,
                                                             self.config.touch_margin)
            else:
                # One context serves every episode, and a plant's sampled output ports keep
                # the last step's contact results through SetDefaultContext and Initialize:
                # the station's ``contact_results`` (drawn by Meshcat's contact visualizer)
                # would show the last episode's contacts at the next one's start. Unsampled
                # ports report the contacts of the current state. (The env's own contact
                # count comes from the geometry: ``station.contacts.count_contacts_between``.)
                plant_config = copy.copy(scenario.plant_config)
                plant_config.use_sampled_output_ports = False
                scenario = scenario.replace(plant_config=plant_config)
                self._backends[topology] = DynamicHandover(MakeHandoverStation(scenario, self._meshcat),
                                                           self.scales, self.reward_weights, self.shield,
                                                           self._meshcat)
        return self._backends[topology]

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.start_episode(self.np_random)
        self.path = self.regrasp = None
        if self.config.motion_mix:
            self.motion = self.motion.replace(kind=str(self.np_random.choice(self.config.motion_mix)))
        if self.motion.kind != "static":  # drawn after the episode: a moving receiver's trial is the still one's
            self.path = draw_receiver_path(self.motion, self.np_random, self._scenario.X_WHand.GetDeterministicValue(),
                                           self.episode.topology)
            if len(self.path.grasps) > 1:
                topology = self.path.grasps[1][1]
                receiver = get_receiver(self._scenario.receiver)
                self.regrasp = (topology, *receiver.sample_posture(topology, self.np_random))
            self.backend.follow(self.path, self.regrasp, self.config.regrasp_way_in)
        self._contacts_so_far = 0
        self._reached = False
        observation, info, _ = self._evaluate(solver_failure=False)
        return observation, info

    def start_episode(self, rng) -> int:
        """Draws an episode from ``rng`` into ``episode`` and poses its ``backend`` at the
        start (a start touching the hand, or a receiver without room, redrawn: module
        docstring); returns the start's contact count (0 unless every draw touched).
        ``reset`` starts episodes so; the batched env (``rl.envs.batched``) the same way for
        many at once, from ``draw_start`` and ``start_kept``."""
        for _ in range(START_ATTEMPTS):
            room = self.draw_start(rng)
            count = self.backend.contact_count()
            if self.start_kept(count, room):
                break
        return count

    def draw_start(self, rng) -> bool:
        """One draw of ``start_episode``: the episode from ``rng`` into ``episode``, its
        ``backend`` posed at the start; returns whether the receiver has room (always, without
        ``receiver_clearance``)."""
        self.episode = sample_episode(rng, self.topologies, self.config.start_noise,
                                      self.config.near_start_fraction, self._scenario.receiver)
        self.backend = self.backend_for(self.episode.topology)
        self.backend.reset(self.episode, self.config.target_source)
        clearance = self.config.receiver_clearance
        return clearance is None or self.backend.object_clearance(self.backend.X_WT) > clearance

    @staticmethod
    def start_kept(count: int, room: bool) -> bool:
        """Whether ``start_episode`` keeps a drawn start of ``count`` contacts with the hand and
        ``room`` (``draw_start``'s answer)."""
        return count == 0 and room

    def close_and_hold(self, timing: TrialTiming | None = None) -> Hold | None:
        """The closing check (``trials.closing``) of this episode's receiver from where the
        episode stands, the clearance shield off until the next reset; None in the kinematic
        fidelity, which simulates no contact."""
        if self.backend is None:
            raise RuntimeError("HandoverEnv.close_and_hold called before reset")
        if self.fidelity != "dynamic":
            return None
        return self.backend.close_and_hold(timing or TrialTiming())

    def step(self, action):
        if self.backend is None:
            raise RuntimeError("HandoverEnv.step called before reset")
        solver_failure = False
        try:
            self.backend.step(action)
        except RuntimeError:
            solver_failure = True
        observation, info, reward = self._evaluate(solver_failure)
        status = info["status"]
        terminated = ((status == Status.SUCCESS and self.config.terminate_on_success)
                      or (status == Status.FAILURE_HUMAN_CONTACT and self.config.terminate_on_contact))
        return observation, reward, terminated, solver_failure, info

    def _evaluate(self, solver_failure: bool):
        # pose_error's distance and orientation error, and the observation, from one relative pose.
        p_TO, orientation_error = relative_pose(self.backend.X_WO, self.backend.X_WT)
        v_WT = np.zeros(3) if self.path is None else self.backend.V_WT  # a still receiver's target stays
        distance = vector_length(p_TO)
        contact_count = 0 if solver_failure else self.backend.contact_count()
        self._contacts_so_far += contact_count
        reached = within_tolerances(distance, orientation_error)
        self._reached |= reached
        status = classify(within_tolerances=reached, touched=self._contacts_so_far > 0, solver_failure=solver_failure)
        info = {
            "distance": float(distance),
            "orientation_error": np.asarray(orientation_error, dtype=float),
            "contact_count": int(contact_count),
            "contacts_so_far": int(self._contacts_so_far),
            "topology": self.episode.topology,
            "reached": self._reached,
            "solver_failure": solver_failure,
            "target_speed": float(np.linalg.norm(v_WT)),
            "status": status,
            "is_success": status == Status.SUCCESS,  # stable-baselines3's success-rate key
        }
        reward = handover_reward(distance, orientation_error, contact_count, self.reward_weights)
        observation = observation_of_relative_pose(p_TO, orientation_error, distance)
        if self.config.observation == "pose_velocity":
            observation = with_target_velocity(observation, self.backend.X_WT, v_WT)
        return observation, info, reward


class TimeoutStatus(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Labels the step on which the ``TimeLimit`` below truncates an unfinished episode:
    ``info["status"]`` FAILURE_TIMEOUT (``trials.outcome.classify`` with ``ended``).
    Registered as an additional wrapper of ``HandoverDrake-v0``."""

    def __init__(self, env: gym.Env):
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        if truncated and info["status"] == Status.IN_PROGRESS:
            info["status"] = classify(within_tolerances=False, touched=False, ended=True)
        return observation, reward, terminated, truncated, info
