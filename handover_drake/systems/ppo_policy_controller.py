"""A saved PPO policy as a Drake LeafSystem, and the loader of a training run's policy.

``load_trained_policy(run_dir, which)`` reads ``best_model.zip`` or ``model.zip`` and
``vecnormalize.pkl`` of a ``python -m handover_drake.train`` run folder into a
``TrainedPolicy`` (``act(observation) -> action``, deterministic, observation
normalised with the run's statistics). ``PpoPolicyController`` runs any such policy
at a fixed rate inside a Diagram; ``add_policy_loop`` wires the full closed loop
around a station: receiver keypoints -> topology -> object pose (the station's
``target.X_WT``) -> observation -> policy -> twist command -> differential IK -> arm.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from handover_drake.systems.handover_observation import OBSERVATION_SIZE
from handover_drake.systems.twist_command import ACTION_SIZE, CONTROL_PERIOD, TwistScales

MODEL_FILES = {"best": "best_model.zip", "final": "model.zip", "pretrained": "pretrained.zip"}
# The normalisation statistics of each model: the cloned policy's are those at the end of cloning.
STATS_FILES = {"best": "vecnormalize.pkl", "final": "vecnormalize.pkl", "pretrained": "pretrained_vecnormalize.pkl"}


class TrainedPolicy:
    """``act(observation (7,)) -> action (6,) in [-1, 1]``: an SB3 model's deterministic
    action on the observation normalised by ``obs_normalizer`` (a VecNormalize, or None)."""

    def __init__(self, model, obs_normalizer=None, name: str = "ppo"):
        self.model = model
        self.obs_normalizer = obs_normalizer
        self.name = name

    def act(self, observation) -> np.ndarray:
        observation = np.asarray(observation, dtype=np.float32).reshape(1, OBSERVATION_SIZE)
        if self.obs_normalizer is not None:
            observation = self.obs_normalizer.normalize_obs(observation)
        action, _ = self.model.predict(observation, deterministic=True)
        return np.clip(np.asarray(action, dtype=float).reshape(ACTION_SIZE), -1.0, 1.0)


class ScriptedServo:
    """The scripted baseline on the same observation: a straight-line proportional servo,
    ``action = clip(-gain * [p_TO / s_p, r_TO / s_r], -1, 1)`` (the twist's scales), i.e.
    full speed along the straight line to the target, then proportional. The default
    gain 0.5 suits the arm's lag (it covers half the way to the commanded pose per
    step): with gain 1 it overshoots (dynamic, hydroelastic: 31 % success in the
    evaluation's trials 0-11 of each topology; gain 0.5: 50 % in trials 1-8)."""

    name = "scripted"

    def __init__(self, scales: TwistScales = TwistScales(), gain: float = 0.5):
        self._scale = np.r_[[scales.translation] * 3, [scales.rotation] * 3]
        self._gain = gain

    def act(self, observation) -> np.ndarray:
        observation = np.asarray(observation, dtype=float)
        return np.clip(-self._gain * observation[:6] / self._scale, -1.0, 1.0)


def load_trained_policy(run_dir, which: str = "best") -> TrainedPolicy:
    """The policy of a run folder; FileNotFoundError / ValueError naming a missing or
    corrupt run folder, model or statistics file."""
    from stable_baselines3 import PPO

    from handover_drake.train import check_model_file, read_run_config

    run_dir = Path(run_dir)
    if which not in MODEL_FILES:
        raise ValueError(f"unknown model {which!r}; expected one of {sorted(MODEL_FILES)}")
    config = read_run_config(run_dir)
    model_path = run_dir / MODEL_FILES[which]
    if which == "best" and not model_path.is_file():
        model_path = run_dir / MODEL_FILES["final"]
    check_model_file(model_path)
    try:
        model = PPO.load(str(model_path), device="auto")
    except Exception as error:
        raise ValueError(f"corrupt model file {model_path}: {error}") from None
    normalizer = None
    if config.normalize:
        stats = run_dir / STATS_FILES[which]
        if not stats.is_file():
            raise FileNotFoundError(f"run folder {run_dir} has no {stats.name} (normalisation statistics)")
        try:
            with open(stats, "rb") as f:
                normalizer = pickle.load(f)
            normalizer.training = False
        except Exception as error:
            raise ValueError(f"corrupt normalisation statistics {stats}: {error}") from None
    return TrainedPolicy(model, normalizer, name=f"ppo ({model_path.name})")


class PpoPolicyController(LeafSystem):
    """Input ``observations`` (7, HandoverObservation); output ``actions`` (6, in
    [-1, 1]) held in discrete state, updated every ``period`` seconds (offset 0) with
    ``policy.act``. The TwistCommand updating at the same instants reads the action
    of the previous period (one control step of delay, as on a real robot)."""

    def __init__(self, policy, period: float = CONTROL_PERIOD):
        super().__init__()
        self._policy = policy
        self.DeclareVectorInputPort("observations", OBSERVATION_SIZE)
        state = self.DeclareDiscreteState(ACTION_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("actions", state)

    def _update(self, context, discrete_state) -> None:
        observation = self.get_input_port().Eval(context)
        discrete_state.get_mutable_vector().SetFromVector(self._policy.act(observation))


def add_policy_loop(builder: DiagramBuilder, station, policy, scales: TwistScales = TwistScales(),
                    shield=None):
    """Closes the loop around ``station`` (already in ``builder``): its ``target.X_WT``
    output -> observation -> PpoPolicyController -> TwistCommand -> ``sawyer.X_WO_desired``,
    the command behind ``shield`` (a ``clearance_shield.ClearanceShield``) if one is given.
    Returns (controller, twist, observation, contacts, reward) systems."""
    from handover_drake.envs.dynamic import add_handover_loop

    twist, observation, contacts, reward = add_handover_loop(
        builder, station, station.GetOutputPort("target.X_WT"), scales, shield=shield)
    controller = builder.AddNamedSystem("ppo_policy_controller", PpoPolicyController(policy))
    builder.Connect(observation.get_output_port(), controller.get_input_port())
    builder.Connect(controller.get_output_port(), twist.GetInputPort("actions"))
    return controller, twist, observation, contacts, reward
