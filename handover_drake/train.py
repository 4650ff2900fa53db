"""Train PPO (stable-baselines3) on HandoverDrake-v0: ``python -m handover_drake.train``.

    python -m handover_drake.train [--preset default|paper] [--run-dir DIR] [--n-envs N]
                                   [--total-timesteps N] [--test]
    python -m handover_drake.train --resume RUN_DIR
    python -m handover_drake.train --preset dynamic --init-from RUN_DIR [--run-dir DIR]

Presets: ``handover_drake/hyperparams/ppo.yml`` (keyed by env id). ``--test`` shrinks
everything (a few hundred steps, tiny rollouts) so that a run takes seconds.

The run folder (default ``runs/<env>_<preset>_<time>``) holds ``config.yml`` (the
resolved preset), ``command.txt`` (the command lines, one per start or resume),
``model.zip`` (final), ``best_model.zip`` (EvalCallback), ``vecnormalize.pkl``
(observation/reward normalisation statistics), ``checkpoints/`` (model and statistics
every ``checkpoint_freq`` steps) and ``tb/`` (TensorBoard). ``--resume RUN_DIR``
continues from the newest checkpoint to the configured budget, so a run killed
mid-way loses at most the last checkpoint interval.

``--init-from RUN_DIR`` starts a new run from another run's policy (its best model and
normalisation statistics; ``config.yml`` records the folder as ``init_from``) instead of
the preset's behaviour cloning: the ``dynamic`` preset fine-tunes a kinematic run in the
dynamic fidelity. The networks must match.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import shlex
import sys
import time
import typing
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from handover_drake.files import write_atomic_with, write_text_atomic
from handover_drake.envs.registration import ENV_ID, MAX_EPISODE_STEPS

PRESETS_FILE = Path(__file__).resolve().parent / "hyperparams" / "ppo.yml"
CHECKPOINT_PREFIX = "rl_model"


# subproc: one process per env (SubprocVecEnv); dummy: every env in the training process,
# stepped in turn (DummyVecEnv): where the env step is cheap, the policy's forward pass and
# SB3's bookkeeping per step cost more than the step, and n envs share them.
VEC_ENVS = ("subproc", "dummy")
IMITATION_KEYS = ("episodes", "epochs", "action_noise", "learning_rate", "freeze_actor_steps")


@dataclass
class TrainConfig:
    """A resolved preset (see ``hyperparams/ppo.yml`` for the meaning of each key)."""

    env_id: str = ENV_ID
    preset: str = "default"
    policy: str = "MlpPolicy"
    n_envs: int = 2
    vec_env: str = "subproc"
    n_eval_envs: int = 1
    total_timesteps: int = 400000
    total_episodes: int = 0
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
    env_kwargs: typing.Dict[str, typing.Any] = field(default_factory=dict)
    imitation: typing.Dict[str, float] = field(default_factory=dict)
    checkpoint_freq: int = 50000
    eval_freq: int = 50000
    n_eval_episodes: int = 12
    seed: int = 0
    init_from: str = ""

    def __post_init__(self):
        if self.total_episodes:
            self.total_timesteps = int(self.total_episodes) * MAX_EPISODE_STEPS
        for name in ("n_envs", "n_eval_envs", "total_timesteps", "n_steps", "batch_size", "n_epochs", "checkpoint_freq",
                     "eval_freq", "n_eval_episodes"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"config: {name} must be >= 1, got {getattr(self, name)}")
        if self.vec_env not in VEC_ENVS:
            raise ValueError(f"config: vec_env must be one of {list(VEC_ENVS)}, got {self.vec_env!r}")
        if not 0 < self.gamma <= 1 or self.learning_rate <= 0:
            raise ValueError("config: need 0 < gamma <= 1 and learning_rate > 0")
        unknown = sorted(set(self.imitation) - set(IMITATION_KEYS))
        if unknown:
            raise ValueError(f"config: unknown imitation keys {unknown}; known: {list(IMITATION_KEYS)}")

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def _config_from_mapping(values: dict, source: str) -> TrainConfig:
    if not isinstance(values, dict):
        raise ValueError(f"malformed config {source}: expected a mapping, got {type(values).__name__}")
    known = {f.name for f in dataclasses.fields(TrainConfig)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"malformed config {source}: unknown keys {unknown}")
    try:
        return TrainConfig(**values)
    except (TypeError, ValueError) as error:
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
        raise ValueError(f"unknown preset {preset!r} for {env_id}; known: {sorted(env_presets)}")
    values = dict(env_presets.get("default", {}))
    values.update(env_presets[preset] or {})
    values.update(env_id=env_id, preset=preset)
    return _config_from_mapping(values, f"{presets_file}:{env_id}.{preset}")


def test_config(config: TrainConfig) -> TrainConfig:
    """``config`` shrunk to seconds: a few hundred steps, tiny rollouts (128 steps of at most
    2 envs) and network."""
    n_envs = min(config.n_envs, 2)
    return dataclasses.replace(config, n_envs=n_envs, total_timesteps=256, total_episodes=0,
                               n_steps=128 // n_envs, batch_size=32,
                               n_epochs=2, net_arch=[16, 16], checkpoint_freq=128, eval_freq=128,
                               n_eval_episodes=1, n_eval_envs=1,
                               env_kwargs={**config.env_kwargs, "max_episode_steps": 40},
                               imitation={**config.imitation, "episodes": 2, "epochs": 2, "freeze_actor_steps": 64}
                               if config.imitation else {})


def read_run_config(run_dir: Path) -> TrainConfig:
    """The TrainConfig of a run folder; FileNotFoundError / ValueError naming the problem."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"run folder not found: {run_dir}")
    path = run_dir / "config.yml"
    if not path.is_file():
        raise FileNotFoundError(f"run folder {run_dir} has no config.yml (not a training run?)")
    try:
        values = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ValueError(f"malformed config {path}: {error}") from None
    return _config_from_mapping(values, str(path))


def make_env_factory(config: TrainConfig, rank: int, **env_overrides):
    """A picklable factory for SubprocVecEnv: the registered env with ``env_kwargs``
    (updated by ``env_overrides``), monitored."""
    return _EnvFactory(config.env_id, {**config.env_kwargs, **env_overrides}, config.seed + rank)


class _EnvFactory:
    def __init__(self, env_id: str, env_kwargs: dict, seed: int):
        self.env_id, self.env_kwargs, self.seed = env_id, env_kwargs, seed

    def __call__(self):
        import gymnasium as gym
        from stable_baselines3.common.monitor import Monitor

        import handover_drake  # noqa: F401  (registers the env in the worker)

        env = gym.make(self.env_id, **self.env_kwargs)
        env.reset(seed=self.seed)
        env.action_space.seed(self.seed)
        return Monitor(env, info_keywords=("status",))


def _vec_env(config: TrainConfig, n_envs: int, rank_offset: int = 0, **env_overrides):
    """``n_envs`` envs of ``config`` (ranks from ``rank_offset``), in ``config.vec_env``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    factories = [make_env_factory(config, rank_offset + i, **env_overrides) for i in range(n_envs)]
    return SubprocVecEnv(factories) if n_envs > 1 and config.vec_env == "subproc" else DummyVecEnv(factories)


def latest_checkpoint(run_dir: Path) -> tuple[Path, Path | None, int] | None:
    """(model zip, vecnormalize pkl or None, steps) of the newest checkpoint, or None."""
    best = None
    for path in (Path(run_dir) / "checkpoints").glob(f"{CHECKPOINT_PREFIX}_*_steps.zip"):
        match = re.fullmatch(rf"{CHECKPOINT_PREFIX}_(\d+)_steps\.zip", path.name)
        if match and (best is None or int(match.group(1)) > best[2]):
            stats = path.with_name(f"{CHECKPOINT_PREFIX}_vecnormalize_{match.group(1)}_steps.pkl")
            best = (path, stats if stats.is_file() else None, int(match.group(1)))
    return best


def check_model_file(path: Path) -> None:
    """FileNotFoundError / ValueError naming a missing or corrupt SB3 model zip."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"model file not found: {path}")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"corrupt model file (not a zip archive): {path}")
    with zipfile.ZipFile(path) as archive:
        if "data" not in archive.namelist() or archive.testzip() is not None:
            raise ValueError(f"corrupt model file (no SB3 'data' entry or bad CRC): {path}")


def train(config: TrainConfig, run_dir: Path, resume: bool = False, progress_bar: bool = True,
          argv: list[str] | None = None) -> Path:
    """Trains (or resumes) in ``run_dir``; returns the path of the final model."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from handover_drake.imitation import FreezeActor
    from handover_drake.systems.ppo_policy_controller import load_trained_policy

    # The source of --init-from is read first: a missing or corrupt one leaves no run folder behind.
    source = load_trained_policy(config.init_from, "best") if config.init_from and not resume else None
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "checkpoints").mkdir(exist_ok=True)
    command = shlex.join([sys.executable, "-m", "handover_drake.train", *(argv or [])])
    previous = (run_dir / "command.txt").read_text() if (run_dir / "command.txt").is_file() else ""
    write_text_atomic(run_dir / "command.txt", previous + command + "\n")
    if not resume:
        write_text_atomic(run_dir / "config.yml", yaml.safe_dump(config.as_dict(), sort_keys=False))

    env = _vec_env(config, config.n_envs)
    # Evaluated on the real start distribution: no curriculum starts near the target.
    eval_env = _vec_env(config, config.n_eval_envs, rank_offset=1000, near_start_fraction=0.0)
    checkpoint = latest_checkpoint(run_dir) if resume else None
    if resume and checkpoint is None and not (run_dir / "model.zip").is_file():
        raise FileNotFoundError(f"run folder {run_dir} has no checkpoint or model.zip to resume from")
    if config.normalize:
        stats = checkpoint[1] if checkpoint else (run_dir / "vecnormalize.pkl" if resume else None)
        if stats is not None and Path(stats).is_file():
            env = VecNormalize.load(str(stats), env)
        else:
            env = VecNormalize(env, gamma=config.gamma)
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False, gamma=config.gamma)

    if resume:
        model_path = checkpoint[0] if checkpoint else run_dir / "model.zip"
        check_model_file(model_path)
        model = PPO.load(str(model_path), env=env, device="auto", tensorboard_log=str(run_dir / "tb"))
    elif source is not None:
        model = _policy_of_run(config, source, env, run_dir)
    else:
        model = _new_model(config, env, run_dir)
        if config.imitation:
            _clone_corridor_servo(config, model, env, run_dir, progress_bar)

    n = config.n_envs
    frozen_steps = int(config.imitation.get("freeze_actor_steps", 0)) if config.imitation and not config.init_from else 0
    callbacks = CallbackList([
        *([FreezeActor(frozen_steps)] if frozen_steps else []),
        CheckpointCallback(save_freq=max(config.checkpoint_freq // n, 1), save_path=str(run_dir / "checkpoints"),
                           name_prefix=CHECKPOINT_PREFIX, save_vecnormalize=config.normalize),
        evaluation_after(frozen_steps)(eval_env, best_model_save_path=str(run_dir),
                                       log_path=str(run_dir / "eval"), eval_freq=max(config.eval_freq // n, 1),
                                       n_eval_episodes=config.n_eval_episodes, deterministic=True, verbose=0),
    ])
    remaining = config.total_timesteps - model.num_timesteps
    started = time.perf_counter()
    try:
        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=callbacks, progress_bar=progress_bar,
                        reset_num_timesteps=not resume, tb_log_name="ppo")
        write_atomic_with(run_dir / "model.zip", model.save)
        if config.normalize:
            write_atomic_with(run_dir / "vecnormalize.pkl", env.save)
    finally:
        env.close()
        eval_env.close()
    print(f"trained {model.num_timesteps} steps in {time.perf_counter() - started:.1f} s -> {run_dir}")
    return run_dir / "model.zip"


def evaluation_after(start: int):
    """An EvalCallback class that neither evaluates nor keeps a best model until ``start``
    env steps: while the actor is frozen (``imitation.FreezeActor``) the policy is still the
    cloned one (kept as ``pretrained.zip``), which would otherwise compete for the best model
    and can win it on 60 noisy episodes (run v20: the clone at 50,000 steps, 72 % on wh in
    the kinematic evaluation against the final model's 93 %)."""
    from stable_baselines3.common.callbacks import EvalCallback

    class EvalAfter(EvalCallback):
        def _on_step(self) -> bool:
            return self.num_timesteps <= start or super()._on_step()

    return EvalAfter


def _new_model(config: TrainConfig, env, run_dir: Path):
    """A new PPO model with ``config``'s hyperparameters on ``env``, logging to ``run_dir/tb``."""
    from stable_baselines3 import PPO

    return PPO(config.policy, env, learning_rate=config.learning_rate, n_steps=config.n_steps,
               batch_size=config.batch_size, n_epochs=config.n_epochs, gamma=config.gamma,
               gae_lambda=config.gae_lambda, clip_range=config.clip_range, ent_coef=config.ent_coef,
               policy_kwargs={"net_arch": list(config.net_arch), "log_std_init": config.log_std_init},
               tensorboard_log=str(run_dir / "tb"), seed=config.seed, device="auto", verbose=0)


def _policy_of_run(config: TrainConfig, source, env, run_dir: Path):
    """A new PPO model (``config``'s hyperparameters) with the policy ``source`` (the
    ``TrainedPolicy`` of the run ``config.init_from``: its best model, else its final one),
    and, with ``normalize``, ``env`` given that run's normalisation statistics. ValueError
    naming a network that does not match."""
    model = _new_model(config, env, run_dir)
    try:
        model.set_parameters(source.model.get_parameters(), exact_match=True, device="auto")
    except (RuntimeError, ValueError) as error:
        raise ValueError(f"cannot start from {source.name} of {config.init_from} (does net_arch "
                         f"{config.net_arch} match?): {error}") from None
    if config.normalize:
        if source.obs_normalizer is None:
            raise ValueError(f"run folder {config.init_from} has no normalisation statistics (normalize: false)")
        env.obs_rms, env.ret_rms = source.obs_normalizer.obs_rms, source.obs_normalizer.ret_rms
    return model


def _clone_corridor_servo(config: TrainConfig, model, env, run_dir: Path, progress: bool) -> None:
    """Warm start (``imitation``): demonstrations of the corridor servo in the training
    env's configuration, the normalisation statistics updated with them, the policy's
    mean action fitted; writes ``pretrained.zip`` (+ its statistics) and prints the loss."""
    from handover_drake.imitation import clone_into, collect_demonstrations

    settings = config.imitation
    started = time.perf_counter()
    demo_env = make_env_factory(config, rank=2000)()
    try:
        observations, actions = collect_demonstrations(
            demo_env, int(settings.get("episodes", 500)), seed=config.seed + 2_000_000,
            action_noise=float(settings.get("action_noise", 0.3)), progress=progress)
    finally:
        demo_env.close()
    if config.normalize:
        env.obs_rms.update(observations)
        observations = env.normalize_obs(observations)
    loss = clone_into(model.policy, observations, actions, epochs=int(settings.get("epochs", 30)),
                      learning_rate=float(settings.get("learning_rate", 1e-3)), seed=config.seed)
    write_atomic_with(run_dir / "pretrained.zip", model.save)
    if config.normalize:
        write_atomic_with(run_dir / "pretrained_vecnormalize.pkl", env.save)
    print(f"cloned the corridor servo: {len(actions)} samples, mse {loss:.4f}, "
          f"{time.perf_counter() - started:.1f} s")


def main(argv: list[str] | None = None) -> Path:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(description="Train PPO on HandoverDrake-v0.")
    parser.add_argument("--preset", default="default", help="preset in hyperparams/ppo.yml")
    parser.add_argument("--env-id", default=ENV_ID)
    parser.add_argument("--run-dir", type=Path, help="run folder (default runs/<env>_<preset>_<time>)")
    parser.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue the run in RUN_DIR")
    parser.add_argument("--init-from", type=Path, metavar="RUN_DIR",
                        help="start from the policy of the run in RUN_DIR instead of behaviour cloning")
    parser.add_argument("--n-envs", type=int, help="override the preset's number of envs")
    parser.add_argument("--total-timesteps", type=int, help="override the preset's budget")
    parser.add_argument("--test", action="store_true", help="shrink everything to seconds")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.resume is not None:
        config = read_run_config(args.resume)
        run_dir = args.resume
    else:
        config = load_preset(args.preset, args.env_id)
        if args.init_from is not None:
            config = dataclasses.replace(config, init_from=str(args.init_from))
        if args.test:
            config = test_config(config)
        run_dir = args.run_dir or Path("runs") / f"{args.env_id}_{args.preset}_{time.strftime('%Y%m%d-%H%M%S')}"
    overrides = {k: v for k, v in (("n_envs", args.n_envs), ("total_timesteps", args.total_timesteps)) if v}
    if overrides:
        config = dataclasses.replace(config, **overrides, total_episodes=0)
        if args.resume is not None:
            write_text_atomic(Path(run_dir) / "config.yml", yaml.safe_dump(config.as_dict(), sort_keys=False))
    return train(config, run_dir, resume=args.resume is not None, progress_bar=not args.no_progress, argv=argv)


if __name__ == "__main__":
    try:
        main()
    except (ValueError, FileNotFoundError) as error:
        sys.exit(f"error: {error}")
