"""Training PPO (stable-baselines3) on HandoverDrake-v0: ``train(config, run_dir)``.

The vec envs come from SB3's ``make_vec_env`` (gym.make with the env's typed config and
the preset's step limit, Monitor with the trial ``status``), or with ``vec_env: batched``
are the slots of one ``HandoverDrakeBatched`` (``rl.envs.batched``) under SB3's
VecMonitor; with ``normalize`` they are wrapped in VecNormalize. With ``imitation`` the policy starts as a behaviour clone of the
corridor servo (``rl.imitation``) and PPO fine-tunes it with the actor frozen at first;
with ``init_from`` it starts from another run's policy. The run folder
(``rl.run_folder``) gets checkpoints every ``checkpoint_freq`` steps, so that
``train(..., resume=True)`` loses at most one interval, and, with each new best model, the
normalisation statistics of that moment (``best_vecnormalize.pkl``).
"""

from __future__ import annotations

import gc
import shlex
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import gymnasium as gym

from handover_drake.files import write_atomic_with, write_text_atomic
from handover_drake.rl.config import TrainConfig
from handover_drake.rl.observation_widening import widened_normalizer, widened_policy_state
from handover_drake.rl.run_folder import (
    CHECKPOINT_PREFIX,
    STATS_FILES,
    check_model_file,
    latest_checkpoint,
    load_trained_policy,
)

# the new inputs' standard deviation where a policy starts from one of a narrower observation:
# the target's velocity (m/s), about a reach's mean speed (a fast reach peaks near 1.5 m/s)
NEW_INPUT_STD = 0.1


def make_vec_env(config: TrainConfig, n_envs: int, seed_offset: int = 0, **env_changes):
    """``n_envs`` monitored envs of ``config`` (``env_changes`` over its env config), reset
    first from seeds ``config.seed + seed_offset + i``, in ``config.vec_env``."""
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    if config.vec_env == "batched":
        from handover_drake.rl.envs.batched import make_batched_env

        env = VecMonitor(make_batched_env(config.env.replace(**env_changes), n_envs, config.max_episode_steps),
                         info_keywords=("status",))
        env.seed(config.seed + seed_offset)
        return env
    vec_env_cls = SubprocVecEnv if n_envs > 1 and config.vec_env == "subproc" else DummyVecEnv
    env_kwargs = {"id": config.env_id, "config": config.env.replace(**env_changes),
                  "max_episode_steps": config.max_episode_steps}
    # gym.make itself rather than the env id: SB3 would ask for a render mode the env does not have
    return sb3_make_vec_env(gym.make, n_envs=n_envs, seed=config.seed + seed_offset, env_kwargs=env_kwargs,
                            vec_env_cls=vec_env_cls, monitor_kwargs={"info_keywords": ("status",)})


def train(config: TrainConfig, run_dir: Path, resume: bool = False, progress_bar: bool = True,
          argv: list[str] | None = None) -> Path:
    """Trains (or resumes) in ``run_dir``; returns the path of the final model."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from handover_drake.rl.imitation import FreezeActor

    # The source of --init-from is read first: a missing or corrupt one leaves no run folder behind.
    source = load_trained_policy(config.init_from, "best") if config.init_from and not resume else None
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "checkpoints").mkdir(exist_ok=True)
    command = shlex.join([sys.executable, "-m", "handover_drake.train", *(argv or [])])
    previous = (run_dir / "command.txt").read_text() if (run_dir / "command.txt").is_file() else ""
    write_text_atomic(run_dir / "command.txt", previous + command + "\n")
    if not resume:
        write_text_atomic(run_dir / "config.yml", config.to_yaml())

    env = make_vec_env(config, config.n_envs)
    # Evaluated on the real start distribution: no curriculum starts near the target.
    eval_env = make_vec_env(config, config.n_eval_envs, seed_offset=1000, near_start_fraction=0.0)
    checkpoint = latest_checkpoint(run_dir) if resume else None
    if resume and checkpoint is None and not (run_dir / "model.zip").is_file():
        raise FileNotFoundError(f"run folder {run_dir} has no checkpoint or model.zip to resume from")
    if config.normalize:
        stats = checkpoint[1] if checkpoint else (run_dir / STATS_FILES["final"] if resume else None)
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
    frozen_steps = config.imitation.freeze_actor_steps if config.imitation and not config.init_from else 0
    callbacks = CallbackList([
        *([FreezeActor(frozen_steps)] if frozen_steps else []),
        CheckpointCallback(save_freq=max(config.checkpoint_freq // n, 1), save_path=str(run_dir / "checkpoints"),
                           name_prefix=CHECKPOINT_PREFIX, save_vecnormalize=config.normalize),
        evaluation_after(frozen_steps)(eval_env, best_model_save_path=str(run_dir),
                                       log_path=str(run_dir / "eval"), eval_freq=max(config.eval_freq // n, 1),
                                       n_eval_episodes=config.n_eval_episodes, deterministic=True, verbose=0,
                                       callback_on_new_best=(statistics_saver(run_dir / STATS_FILES["best"])
                                                             if config.normalize else None)),
    ])
    remaining = config.total_timesteps - model.num_timesteps
    started = time.perf_counter()
    try:
        if remaining > 0:
            bar = [_progress_bar()] if progress_bar else []
            with built_objects_frozen():
                model.learn(total_timesteps=remaining, callback=CallbackList([callbacks, *bar]),
                            reset_num_timesteps=not resume, tb_log_name="ppo")
        write_atomic_with(run_dir / "model.zip", model.save)
        if config.normalize:
            write_atomic_with(run_dir / STATS_FILES["final"], env.save)
    finally:
        env.close()
        eval_env.close()
    print(f"trained {model.num_timesteps} steps in {time.perf_counter() - started:.1f} s -> {run_dir}")
    return run_dir / "model.zip"


@contextmanager
def built_objects_frozen():
    """While in it, every object built before (the stations, the envs, the model) is out of
    the cyclic garbage collector's view (``gc.freeze``): they live for the whole training, and
    the full collections that the envs' per-step info dicts trigger would otherwise walk all
    of them (a fifth of PPO's time on the batched env, benchmarks/train_speed.py). After it
    (``gc.unfreeze``) they are collected as before."""
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def _progress_bar():
    """SB3's progress bar drawn by plain tqdm, the one progress style of every long job here
    (demo, evaluate, the demonstrations; SB3's own bar is tqdm.rich)."""
    from stable_baselines3.common.callbacks import ProgressBarCallback
    from tqdm import tqdm

    class PlainProgressBar(ProgressBarCallback):
        def _on_training_start(self) -> None:
            self.pbar = tqdm(total=self.locals["total_timesteps"] - self.model.num_timesteps, desc="PPO", unit="step")

    return PlainProgressBar()


def evaluation_after(start: int):
    """An EvalCallback class that neither evaluates nor keeps a best model until ``start``
    env steps: while the actor is frozen (``imitation.FreezeActor``) the policy is still the
    cloned one (kept as ``pretrained.zip``), which would otherwise compete for the best model
    and can win it on a few noisy evaluation episodes."""
    from stable_baselines3.common.callbacks import EvalCallback

    class EvalAfter(EvalCallback):
        def _on_step(self) -> bool:
            return self.num_timesteps <= start or super()._on_step()

    return EvalAfter


def statistics_saver(path: Path):
    """A callback for EvalCallback's ``callback_on_new_best``: writes the training env's
    VecNormalize (``model.get_vec_normalize_env()``, the statistics the new best model was
    just evaluated with) to ``path``, atomically."""
    from stable_baselines3.common.callbacks import BaseCallback

    class SaveStatistics(BaseCallback):
        def _on_step(self) -> bool:
            write_atomic_with(path, self.model.get_vec_normalize_env().save)
            return True

    return SaveStatistics()


def _new_model(config: TrainConfig, env, run_dir: Path):
    """A new PPO model with ``config``'s hyperparameters on ``env``, logging to ``run_dir/tb``.
    Its Adam is torch's fused one: the same update, 10-15 % less of PPO's time on a CPU
    (benchmarks/train_speed.py's profile: the updates are half of it on the batched env)."""
    from stable_baselines3 import PPO

    return PPO(config.policy, env, learning_rate=config.learning_rate, n_steps=config.n_steps,
               batch_size=config.batch_size, n_epochs=config.n_epochs, gamma=config.gamma,
               gae_lambda=config.gae_lambda, clip_range=config.clip_range, ent_coef=config.ent_coef,
               policy_kwargs={"net_arch": list(config.net_arch), "log_std_init": config.log_std_init,
                              "optimizer_kwargs": {"fused": True}},
               tensorboard_log=str(run_dir / "tb"), seed=config.seed, device="auto", verbose=0)


def _policy_of_run(config: TrainConfig, source, env, run_dir: Path):
    """A new PPO model (``config``'s hyperparameters) with the policy ``source`` (the
    ``TrainedPolicy`` of the run ``config.init_from``: its best model, else its final one),
    and, with ``normalize``, ``env`` given that run's normalisation statistics. A source of a
    narrower observation (``pose`` for ``pose_velocity``) starts the wider policy as itself
    (``rl.observation_widening``; a fresh optimiser; the new inputs' statistics at
    ``NEW_INPUT_STD``). ValueError
    naming a network that does not match."""
    model = _new_model(config, env, run_dir)
    size = env.observation_space.shape[0]
    try:
        if source.model.observation_space.shape[0] == size:  # the policy and its optimiser's state
            model.set_parameters(source.model.get_parameters(), exact_match=True, device="auto")
        else:
            model.policy.load_state_dict(widened_policy_state(source.model.policy.state_dict(),
                                                              model.policy.state_dict()))
    except (RuntimeError, ValueError) as error:
        raise ValueError(f"cannot start from {source.name} of {config.init_from} (does net_arch "
                         f"{config.net_arch} match?): {error}") from None
    if config.normalize:
        if source.obs_normalizer is None:
            raise ValueError(f"run folder {config.init_from} has no normalisation statistics (normalize: false)")
        env.obs_rms = widened_normalizer(source.obs_normalizer.obs_rms, size, NEW_INPUT_STD)
        env.ret_rms = source.obs_normalizer.ret_rms
    return model


def _clone_corridor_servo(config: TrainConfig, model, env, run_dir: Path, progress: bool) -> None:
    """Warm start (``imitation``): demonstrations of the corridor servo in the training
    env's configuration, the normalisation statistics updated with them, the policy's
    mean action fitted; writes ``pretrained.zip`` (+ its statistics) and prints the loss."""
    from handover_drake.rl.imitation import clone_into, collect_batched_demonstrations, collect_demonstrations

    settings = config.imitation
    started = time.perf_counter()
    if config.vec_env == "batched":
        demo_env = make_vec_env(config, config.n_envs, seed_offset=2000)
        collect = collect_batched_demonstrations
    else:
        demo_env = make_vec_env(config, 1, seed_offset=2000).envs[0]
        collect = collect_demonstrations
    try:
        observations, actions = collect(demo_env, settings.episodes, seed=config.seed + 2_000_000,
                                        action_noise=settings.action_noise, progress=progress)
    finally:
        demo_env.close()
    if config.normalize:
        env.obs_rms.update(observations)
        observations = env.normalize_obs(observations)
    loss = clone_into(model.policy, observations, actions, epochs=settings.epochs,
                      learning_rate=settings.learning_rate, seed=config.seed)
    write_atomic_with(run_dir / "pretrained.zip", model.save)
    if config.normalize:
        write_atomic_with(run_dir / "pretrained_vecnormalize.pkl", env.save)
    print(f"cloned the corridor servo: {len(actions)} samples, mse {loss:.4f}, "
          f"{time.perf_counter() - started:.1f} s")
