"""A shipped policy's training pipeline in one call (``PIPELINES``): the still receiver's
``shipped`` is ``default`` -> ``clearance`` -> ``dynamic``; ``shipped_following`` (a moving
receiver, issue 32) is ``following`` (which starts from ``shipped``) -> ``following_dynamic``.

``rebuild_shipped(root, policy)`` trains each stage in ``root/<preset>``, each after the first
``init_from`` the one before (README, "Everyday commands", by hand). A stage whose folder
has its ``model.zip`` is kept, one with checkpoints only is resumed: an interrupted rebuild
continues where it stopped. ``batched`` N trains the kinematic stages (``default``,
``clearance``; the batched env refuses a moving receiver) on N slots of
``HandoverDrakeBatched`` (``rl.config.batched_config``, then ``BATCHED_STAGE_CHANGES``;
None: ``PIPELINE_BATCHED`` where the policy has one; 0: the presets' own vec envs); the
``dynamic`` stage keeps its single dynamic envs and runs ``PIPELINE_TIMESTEPS`` steps, a
sixth of its preset's, for the pipeline's time (one value tried; its policy on validation
seeds: docs/results/training.md). ``seed`` replaces every stage's preset seed (the training
seed). ``test`` shrinks every stage to seconds (``rl.config.test_config``, at most 2 slots). Each stage's
wall time is printed (``stage_times`` reads it back).
"""

from __future__ import annotations

import re
import time
from pathlib import Path

from handover_drake.rl.config import SHIPPED_NAME, batched_config, load_preset, test_config
from handover_drake.rl.run_folder import latest_checkpoint
from handover_drake.rl.training import train

PIPELINES = {SHIPPED_NAME: ("default", "clearance", "dynamic"),
             "shipped_following": ("following", "following_dynamic")}
PIPELINE_TIMESTEPS = {"dynamic": 10240}  # stages run for fewer steps than their presets': 10 rollouts of 2 x 512
# The pipeline's batched slots where none are given: the default preset on 128 slots scored 98 %
# in kinematic validation (docs/results/speeds.md), its clearance stage on 128 slots 98 % without the
# shield and 100 % behind it (docs/results/training.md).
PIPELINE_BATCHED = {SHIPPED_NAME: 128}
# A batched stage's hyperparameters other than its preset's. clearance: minibatches of 512 (the
# default preset's), chosen on validation seeds (kinematic, base 0, 50 trials x 6, after the default
# preset on 128 slots): 98 % success / 5 touches of 300 without the shield, 100 % / 0 behind it; with
# the preset's 256, 98 % / 7 touches and 100 % / 0 (docs/results/training.md).
BATCHED_STAGE_CHANGES = {"clearance": {"batch_size": 512}}


def stage_config(preset: str, previous: Path | None, batched: int | None = None, test: bool = False,
                 seed: int | None = None):
    """The TrainConfig of the stage ``preset`` after the run folder ``previous`` (None: the
    first stage): ``init_from`` it, its steps from ``PIPELINE_TIMESTEPS`` where given there,
    ``test``, ``batched`` and ``seed`` as in ``rebuild_shipped``."""
    config = load_preset(preset)
    if seed is not None:
        config = config.replace(seed=seed)
    if previous is not None:
        config = config.replace(init_from=str(previous))
    if preset in PIPELINE_TIMESTEPS:
        config = config.replace(total_timesteps=PIPELINE_TIMESTEPS[preset], total_episodes=0)
    if batched and config.env.fidelity == "kinematic":
        config = batched_config(config, batched).replace(**BATCHED_STAGE_CHANGES.get(preset, {}))
    if test:  # after batching: a smoke run on at most 2 slots
        config = test_config(config)
    return config


def rebuild_shipped(root: Path, batched: int | None = None, test: bool = False, progress: bool = True,
                    argv: list[str] | None = None, policy: str = SHIPPED_NAME, seed: int | None = None) -> Path:
    """Trains the stages of ``policy`` (``PIPELINES``; module docstring); returns the last
    stage's run folder. Prints each stage's wall time and the total."""
    if policy not in PIPELINES:
        raise ValueError(f"unknown shipped policy {policy!r}; expected one of {sorted(PIPELINES)}")
    if batched is None:
        batched = PIPELINE_BATCHED.get(policy)
    root = Path(root)
    previous, started = None, time.perf_counter()
    stages = PIPELINES[policy]
    for preset in stages:
        run_dir = root / preset
        if (run_dir / "model.zip").is_file():
            print(f"{preset}: kept {run_dir} (it has its model.zip)")
            previous = run_dir
            continue
        config = stage_config(preset, previous, batched, test, seed)
        resume = run_dir.is_dir() and latest_checkpoint(run_dir) is not None
        stage_started = time.perf_counter()
        train(config, run_dir, resume=resume, progress_bar=progress, argv=argv)
        print(f"{preset}: {time.perf_counter() - stage_started:.1f} s -> {run_dir}", flush=True)
        previous = run_dir
    print(f"rebuilt {' -> '.join(stages)} in {time.perf_counter() - started:.1f} s -> {previous}")
    return previous


STAGE_LINE = re.compile(r"^(\w+): ([0-9.]+) s -> ", flags=re.M)  # a trained stage's line above


def stage_times(printout: str) -> dict[str, float]:
    """{stage: wall seconds} of the stages that ``rebuild_shipped``'s ``printout`` trained."""
    return {stage: float(wall) for stage, wall in STAGE_LINE.findall(printout)}
