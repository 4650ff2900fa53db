"""``TrainConfig``: a resolved PPO preset, typed, read and written as YAML.

Presets live in ``rl/hyperparams/ppo.yml`` keyed by env id (rl-baselines3-zoo style): a
preset's keys override the env's ``default`` preset. Configs are read through Drake's
``yaml_load_typed`` (the same typed loader as the station's ``Scenario``): an unknown key
or a value of the wrong type, in a preset or a run folder's ``config.yml``, is a
ValueError naming it. ``env`` is the env's typed configuration
(``rl.env_config.HandoverEnvConfig``), ``imitation`` the behaviour-cloning warm start
(``ImitationConfig``, null for none).
"""


import dataclasses
import typing
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from handover_drake.rl.env_config import HandoverEnvConfig
from handover_drake.rl.envs.registration import ENV_ID, MAX_EPISODE_STEPS

PRESETS_FILE = Path(__file__).resolve().parent / "hyperparams" / "ppo.yml"
SHIPPED = Path(__file__).resolve().parent / "shipped"  # the run folder of the policy shipped with the package
SHIPPED_NAME = "shipped"  # a run folder argument that names it
# The policies shipped with the package, by the run folder argument that names each: the
# still receiver's (the paper's 7-D observation) and the one following a moving receiver
# (issue 32: `pose_velocity`, trained by `train --pipeline ROOT --policy shipped_following`).
SHIPPED_POLICIES = {SHIPPED_NAME: SHIPPED, "shipped_following": SHIPPED.with_name("shipped_following")}
# subproc: one process per env (SubprocVecEnv); dummy: every env in the training process,
# stepped in turn (DummyVecEnv): where the env step is cheap, the policy's forward pass and
# SB3's bookkeeping per step cost more than the step, and n envs share them; batched: the
# n envs as the slots of one HandoverDrakeBatched (rl.envs.batched, kinematic only), stepped
# together as arrays.
VEC_ENVS = ("subproc", "dummy", "batched")


@dataclass
class ImitationConfig:
    """Behaviour cloning of the corridor servo before PPO (``rl.imitation``): ``episodes``
    of demonstrations with ``action_noise`` on the executed action, ``epochs`` of fitting at
    ``learning_rate``, then PPO with the actor frozen for ``freeze_actor_steps`` env steps."""

    episodes: int = 500
    epochs: int = 30
    action_noise: float = 0.3
    learning_rate: float = 1.0e-3
    freeze_actor_steps: int = 0


@dataclass
class TrainConfig:
    """A resolved preset (``rl/hyperparams/ppo.yml`` says what each key means)."""

    env_id: str = ENV_ID
    preset: str = "default"
    policy: str = "MlpPolicy"
    n_envs: int = 2
    vec_env: str = "subproc"
    n_eval_envs: int = 1
    total_timesteps: int = 400000
    total_episodes: int = 0
    max_episode_steps: int = MAX_EPISODE_STEPS
    learning_rate: float = 3.0e-4
    n_steps: int = 1024
    batch_size: int = 256
    n_epochs: int = 10
    gamma: float = 0.98
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    log_std_init: float = -1.0
    net_arch: typing.List[int] = field(default_factory=lambda: [64, 64])
    normalize: bool = True
    env: HandoverEnvConfig = field(default_factory=HandoverEnvConfig)
    imitation: typing.Optional[ImitationConfig] = None
    checkpoint_freq: int = 50000
    eval_freq: int = 50000
    n_eval_episodes: int = 12
    seed: int = 0
    init_from: str = ""

    def validated(self) -> "TrainConfig":
        """``self`` with ``total_episodes`` turned into steps; ValueError naming a bad value."""
        if self.total_episodes:
            self.total_timesteps = int(self.total_episodes) * self.max_episode_steps
        for name in ("n_envs", "n_eval_envs", "total_timesteps", "max_episode_steps", "n_steps", "batch_size",
                     "n_epochs", "checkpoint_freq", "eval_freq", "n_eval_episodes"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"config: {name} must be >= 1, got {getattr(self, name)}")
        if self.vec_env not in VEC_ENVS:
            raise ValueError(f"config: vec_env must be one of {list(VEC_ENVS)}, got {self.vec_env!r}")
        if not 0 < self.gamma <= 1 or self.learning_rate <= 0:
            raise ValueError("config: need 0 < gamma <= 1 and learning_rate > 0")
        self.env.validated()
        if self.vec_env == "batched" and self.env.fidelity != "kinematic":
            raise ValueError(f"config: vec_env batched needs the kinematic fidelity, got {self.env.fidelity!r}")
        return self

    def replace(self, **changes) -> "TrainConfig":
        return dataclasses.replace(self, **changes).validated()

    def to_yaml(self) -> str:
        return yaml_dump_typed(self)


def _parse(text: str, source: str) -> TrainConfig:
    try:
        return yaml_load_typed(schema=TrainConfig, data=text).validated()
    except (RuntimeError, ValueError, yaml.YAMLError) as error:
        raise ValueError(f"malformed config {source}: {error}") from None


def load_preset(preset: str, env_id: str = ENV_ID, presets_file: Path = PRESETS_FILE) -> TrainConfig:
    """The ``preset`` of ``env_id`` (over the env's ``default``); ValueError naming an
    unknown env id or preset, or a malformed file."""
    try:
        presets = yaml.safe_load(Path(presets_file).read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ValueError(f"malformed presets file {presets_file}: {error}") from None
    if not isinstance(presets, dict) or env_id not in presets:
        raise ValueError(f"no presets for env {env_id!r} in {presets_file}")
    env_presets = presets[env_id]
    if preset not in env_presets:
        raise ValueError(f"unknown preset {preset!r} for {env_id}; known: {preset_names(env_id, presets_file)}")
    values = dict(env_presets.get("default") or {})
    values.update(env_presets[preset] or {})
    values.update(env_id=env_id, preset=preset)
    return _parse(yaml.safe_dump(values), f"{presets_file}:{env_id}.{preset}")


def preset_names(env_id: str = ENV_ID, presets_file: Path = PRESETS_FILE) -> list[str]:
    """The preset names of ``env_id`` in ``presets_file``."""
    presets = yaml.safe_load(Path(presets_file).read_text()) or {}
    return sorted(presets.get(env_id) or {})


def test_config(config: TrainConfig) -> TrainConfig:
    """``config`` shrunk to seconds: a few hundred steps of 40-step episodes, tiny rollouts
    (128 steps of at most 2 envs) and network (a fine-tuning keeps its ``init_from`` run's)."""
    n_envs = min(config.n_envs, 2)
    net_arch = read_run_config(config.init_from).net_arch if config.init_from else [16, 16]
    imitation = (dataclasses.replace(config.imitation, episodes=2, epochs=2, freeze_actor_steps=64)
                 if config.imitation else None)
    return config.replace(n_envs=n_envs, total_timesteps=256, total_episodes=0, max_episode_steps=40,
                          n_steps=128 // n_envs, batch_size=32, n_epochs=2, net_arch=net_arch, checkpoint_freq=128,
                          eval_freq=128, n_eval_episodes=1, n_eval_envs=1, imitation=imitation)


def batched_config(config: TrainConfig, n_envs: int) -> TrainConfig:
    """``config`` on ``n_envs`` slots of the batched env (``vec_env: batched``), with the
    same steps per PPO rollout (``n_envs * n_steps``) but at least ``MIN_SLOT_STEPS`` per
    slot (a longer rollout on more slots), and its evaluations' episodes all run at once
    (``n_eval_envs = n_eval_episodes``: each slot of the evaluation's batched env runs one)."""
    n_steps = max(MIN_SLOT_STEPS, config.n_envs * config.n_steps // n_envs)
    return config.replace(vec_env="batched", n_envs=n_envs, n_steps=n_steps, n_eval_envs=config.n_eval_episodes)


# Each slot's steps per rollout at the least: the default preset on 128 slots with 8 steps each
# (its 1,024-step rollout) collapsed in kinematic validation (0 %), with 16 (a rollout of 2,048)
# it scored 98 % (docs/results/speeds.md; 64 slots keep the preset's 16).
MIN_SLOT_STEPS = 16


def resolve_run_dir(run_dir) -> Path:
    """``run_dir`` as a path: a shipped policy's folder for its name (``SHIPPED_POLICIES``:
    ``shipped``, ``shipped_following``; unless a folder of that name exists here)."""
    run_dir = Path(run_dir)
    return SHIPPED_POLICIES.get(str(run_dir), run_dir) if not run_dir.exists() else run_dir


def is_shipped(run_dir) -> bool:
    """Whether ``run_dir`` is (the name of) a policy shipped with the package."""
    return resolve_run_dir(run_dir) in SHIPPED_POLICIES.values()


def read_run_config(run_dir: Path) -> TrainConfig:
    """The TrainConfig of a run folder; FileNotFoundError / ValueError naming the problem."""
    run_dir = resolve_run_dir(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"run folder not found: {run_dir}")
    path = run_dir / "config.yml"
    if not path.is_file():
        raise FileNotFoundError(f"run folder {run_dir} has no config.yml (not a training run?)")
    return _parse(path.read_text(), str(path))
