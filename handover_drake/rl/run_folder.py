"""A training run's folder: its files, its checkpoints and the policy it trained.

The folder (``python -m handover_drake.train``) holds ``config.yml`` (the resolved
``rl.config.TrainConfig``), ``command.txt``, ``model.zip`` (final), ``best_model.zip``
(EvalCallback), ``pretrained.zip`` (the behaviour-cloned start), their observation/reward
normalisation statistics (``STATS_FILES``: ``vecnormalize.pkl`` at the end of training,
``best_vecnormalize.pkl`` as they were when the best model was saved), ``checkpoints/``
and ``tb/`` (TensorBoard). ``load_trained_policy(run_dir, which)`` reads one of its models
with its statistics into a ``TrainedPolicy``. The package ships two trained policies: the
default preset's best model with its statistics (``vecnormalize.pkl``) and config in
``rl/shipped/`` (``rl.config.SHIPPED``; ``load_shipped_policy()``, or the run folder name
``shipped`` wherever a run folder is asked for), and the policy following a moving receiver in ``rl/shipped_following/`` (the
name ``shipped_following``); ``ship_run(run_dir, destination)`` copies a run's into place.
"""

from __future__ import annotations

import pickle
import re
import zipfile
from pathlib import Path

import numpy as np

from handover_drake.control.twist_command import ACTION_SIZE, TwistScales
from handover_drake.files import write_bytes_atomic
from handover_drake.rl.config import SHIPPED, SHIPPED_POLICIES, read_run_config, resolve_run_dir

CHECKPOINT_PREFIX = "rl_model"
MODEL_FILES = {"best": "best_model.zip", "final": "model.zip", "pretrained": "pretrained.zip"}
# The normalisation statistics of each model: the best model's are those of the moment it was
# saved, the cloned policy's those at the end of cloning. A run folder written before the best
# model had its own (and a shipped policy's folder, whose vecnormalize.pkl is its model's) has
# only the final ones: its best model reads those (FALLBACK_STATS_FILE).
STATS_FILES = {"best": "best_vecnormalize.pkl", "final": "vecnormalize.pkl",
               "pretrained": "pretrained_vecnormalize.pkl"}
FALLBACK_STATS_FILE = STATS_FILES["final"]
# A trained policy's name in results files written before it named its run folder (any run's).
LEGACY_NAME = re.compile(r"ppo \([^()]+\.zip\)")


class TrainedPolicy:
    """``act(observation) -> action (6,) in [-1, 1]``: an SB3 model's deterministic action
    on the observation (the model's size: 7 for ``pose``, 10 for ``pose_velocity``)
    normalised by ``obs_normalizer`` (a VecNormalize, or None); ``scales``: the twist
    command's scales it was trained with (its run config's, ``HandoverEnvConfig.twist_scales``)."""

    def __init__(self, model, obs_normalizer=None, name: str = "ppo", scales: TwistScales = TwistScales()):
        self.model = model
        self.obs_normalizer = obs_normalizer
        self.name = name
        self.scales = scales

    @property
    def observation_size(self) -> int:
        """How many entries the observation has (7: ``pose``; 10: ``pose_velocity``)."""
        return int(self.model.observation_space.shape[0])

    def act(self, observation) -> np.ndarray:
        observation = np.asarray(observation, dtype=np.float32).reshape(1, self.observation_size)
        if self.obs_normalizer is not None:
            observation = self.obs_normalizer.normalize_obs(observation)
        action, _ = self.model.predict(observation, deterministic=True)
        return np.clip(np.asarray(action, dtype=float).reshape(ACTION_SIZE), -1.0, 1.0)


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


def latest_checkpoint(run_dir: Path) -> tuple[Path, Path | None, int] | None:
    """(model zip, vecnormalize pkl or None, steps) of the newest checkpoint, or None."""
    best = None
    for path in (Path(run_dir) / "checkpoints").glob(f"{CHECKPOINT_PREFIX}_*_steps.zip"):
        match = re.fullmatch(rf"{CHECKPOINT_PREFIX}_(\d+)_steps\.zip", path.name)
        if match and (best is None or int(match.group(1)) > best[2]):
            stats = path.with_name(f"{CHECKPOINT_PREFIX}_vecnormalize_{match.group(1)}_steps.pkl")
            best = (path, stats if stats.is_file() else None, int(match.group(1)))
    return best


def load_shipped_policy() -> TrainedPolicy:
    """The policy shipped with the package (module docstring)."""
    return load_trained_policy(SHIPPED, "best")


def run_folder_label(run_dir) -> str:
    """What the user selected ``run_dir`` by: a shipped policy's name (``shipped``,
    ``shipped_following``), or the run folder's path."""
    resolved = resolve_run_dir(run_dir)
    return next((name for name, folder in SHIPPED_POLICIES.items() if folder == resolved), str(Path(run_dir)))


def model_statistics_file(run_dir: Path, which: str) -> Path:
    """The normalisation statistics of ``run_dir``'s model ``which`` (``STATS_FILES``): the
    best model's own where the run folder has them, else ``FALLBACK_STATS_FILE`` (a run
    folder written before the best model had its own, a shipped policy's folder, a run
    with no best model: "best" is then the final model)."""
    stats = Path(run_dir) / STATS_FILES[which]
    if which == "best" and not (stats.is_file() and (Path(run_dir) / MODEL_FILES["best"]).is_file()):
        return stats.with_name(FALLBACK_STATS_FILE)
    return stats


def load_trained_policy(run_dir, which: str = "best", label: str | None = None) -> TrainedPolicy:
    """The policy of a run folder (``which`` in ``MODEL_FILES``; "best" falls back to the
    final model) with its statistics (``model_statistics_file``), named by ``label`` (by
    default ``run_folder_label(run_dir)``) and its model file, e.g. ``shipped_following
    (best_model.zip)``; FileNotFoundError / ValueError naming a missing or corrupt run
    folder, model or statistics file."""
    from stable_baselines3 import PPO

    label = run_folder_label(run_dir) if label is None else label
    run_dir = resolve_run_dir(run_dir)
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
        stats = model_statistics_file(run_dir, which)
        if not stats.is_file():
            raise FileNotFoundError(f"run folder {run_dir} has no {stats.name} (normalisation statistics)")
        try:
            with open(stats, "rb") as f:
                normalizer = pickle.load(f)
            normalizer.training = False
        except Exception as error:
            raise ValueError(f"corrupt normalisation statistics {stats}: {error}") from None
    return TrainedPolicy(model, normalizer, name=f"{label} ({model_path.name})", scales=config.env.twist_scales())


# A shipped policy's folder: its config, its model and that model's statistics.
SHIPPED_FILES = ("config.yml", MODEL_FILES["best"], FALLBACK_STATS_FILE)


def ship_run(run_dir, destination: Path = SHIPPED) -> list[Path]:
    """Copies ``run_dir``'s best model, its statistics (``model_statistics_file``, written
    as the shipped folder's ``vecnormalize.pkl``) and its config into ``destination`` (a
    shipped policy's folder, ``rl.config.SHIPPED_POLICIES``), after loading them once;
    returns the written paths. ValueError where the run observes otherwise than the policy
    it would replace (the shipped policy of a still receiver ``pose``, the following one
    ``pose_velocity``)."""
    run_dir = Path(run_dir)
    load_trained_policy(run_dir, "best")
    if not (run_dir / MODEL_FILES["best"]).is_file():
        raise FileNotFoundError(f"run folder {run_dir} has no {MODEL_FILES['best']} to ship")
    wanted = read_run_config(destination).env.observation if (destination / "config.yml").is_file() else None
    observation = read_run_config(run_dir).env.observation
    if wanted is not None and observation != wanted:
        raise ValueError(f"run folder {run_dir} observes {observation!r}, the policy in {destination} {wanted!r}: "
                         "ship it as the other shipped policy (train --policy)")
    sources = {"config.yml": run_dir / "config.yml", MODEL_FILES["best"]: run_dir / MODEL_FILES["best"],
               FALLBACK_STATS_FILE: model_statistics_file(run_dir, "best")}
    return [write_bytes_atomic(destination / name, sources[name].read_bytes()) for name in SHIPPED_FILES]
