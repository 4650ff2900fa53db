"""``python -m handover_drake.train``: PPO on HandoverDrake-v0 (stable-baselines3).

    python -m handover_drake.train [--preset NAME] [--run-dir DIR] [--n-envs N] [--batched N]
                                   [--total-timesteps N] [--test]
    python -m handover_drake.train --resume RUN_DIR
    python -m handover_drake.train --preset dynamic --init-from RUN_DIR [--run-dir DIR]
    python -m handover_drake.train --preset dynamic --init-from runs/clearance --run-dir runs/shipped --ship
    python -m handover_drake.train --pipeline runs/rebuild [--batched N] [--seed N] [--ship]
    python -m handover_drake.train --pipeline runs/following --policy shipped_following [--ship]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from handover_drake.cli.durations import (
    TRAIN_CLEARANCE,
    TRAIN_DEFAULT,
    TRAIN_DYNAMIC,
    TRAIN_FOLLOWING,
    TRAIN_FOLLOWING_DYNAMIC,
)
from handover_drake.cli.errors import run_command
from handover_drake.files import write_text_atomic
from handover_drake.rl.config import (
    PRESETS_FILE,
    SHIPPED_NAME,
    SHIPPED_POLICIES,
    batched_config,
    load_preset,
    preset_names,
    read_run_config,
    test_config,
)
from handover_drake.rl.envs.registration import ENV_ID
from handover_drake.rl.pipeline import PIPELINES, rebuild_shipped
from handover_drake.rl.run_folder import ship_run
from handover_drake.rl.training import train

EPILOG = f"""presets ({PRESETS_FILE.relative_to(PRESETS_FILE.parents[2])}):
  default   behaviour-cloned corridor servo, then PPO on the kinematic env, 600,000 steps
            ({TRAIN_DEFAULT} on 2 CPU cores; 8 envs in one process)
  paper     the paper's hyperparameters, PPO alone, 20,000 episodes (hours)
  clearance fine-tuning of a run (--init-from) to keep 2 mm clear of the receiver's hand,
            kinematic, 300,000 steps ({TRAIN_CLEARANCE} on one core)
  dynamic   fine-tuning of a run (--init-from) in the dynamic fidelity, 60,000 steps
            ({TRAIN_DYNAMIC} on 2 cores)
  following the shipped policy fine-tuned to follow a moving receiver (observation
            pose_velocity, every motion kind, the twist following the target), kinematic,
            150,000 steps ({TRAIN_FOLLOWING} on 2 loaded cores)
  following_dynamic
            fine-tuning of a following run (--init-from) in the dynamic fidelity, 20,000
            steps ({TRAIN_FOLLOWING_DYNAMIC} on 2 loaded cores)
The shipped policy is default -> clearance -> dynamic, each stage --init-from the one
before, the last with --ship (README, "Everyday commands"); --pipeline ROOT runs the three.
The following policy (shipped_following) is following -> following_dynamic: --pipeline ROOT
--policy shipped_following runs the two.
--batched N trains a kinematic preset on N slots of the batched env (HandoverDrakeBatched,
rl/envs/batched.py: the same episodes as the single env, stepped as arrays). The rollout
keeps the preset's steps, but at least 16 per slot (the default preset with 8 or 4 a slot
collapsed), so N > 64 lengthens it; N = 64 and 128 were validated (docs/results/speeds.md).
--test shrinks any preset to seconds (a smoke test: its policy is untrained).
Writes into the run folder: config.yml, command.txt, the models (best_model.zip, model.zip,
pretrained.zip: the behaviour clone) with their statistics (*vecnormalize.pkl), checkpoints/,
the evaluations during training (eval/) and TensorBoard logs (tb/)."""


FINE_TUNING_PRESETS = ("clearance", "dynamic", "following_dynamic")  # presets that start from another run's policy (--init-from)


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m handover_drake.train", description="Train PPO on HandoverDrake-v0.",
                                     epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--preset", default="default", choices=preset_names(), help="preset (default: default)")
    parser.add_argument("--run-dir", type=Path, help="run folder (default runs/<env>_<preset>_<time>)")
    parser.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue the run in RUN_DIR")
    parser.add_argument("--init-from", type=Path, metavar="RUN_DIR",
                        help="start from the policy of the run in RUN_DIR instead of behaviour cloning")
    parser.add_argument("--n-envs", type=int, metavar="N", help="override the preset's number of envs")
    parser.add_argument("--total-timesteps", type=int, metavar="N", help="override the preset's budget")
    parser.add_argument("--seed", type=int, metavar="N",
                        help="the training seed instead of the preset's (0); with --pipeline, every stage's")
    parser.add_argument("--batched", type=int, metavar="N",
                        help="train on N slots of the batched kinematic env (HandoverDrakeBatched, one process; "
                             "the same steps per rollout); kinematic presets only")
    parser.add_argument("--pipeline", type=Path, metavar="ROOT",
                        help="rebuild the shipped policy's stages default -> clearance -> dynamic in ROOT/<preset> "
                             "(rl/pipeline.py; resumable; its kinematic stages on 128 slots of the batched env, "
                             "--batched N for N, --batched 0 for the presets' own envs; --seed, --test, --ship)")
    parser.add_argument("--policy", choices=sorted(PIPELINES), default=SHIPPED_NAME,
                        help="the shipped policy that --pipeline rebuilds and --ship replaces: shipped (a still "
                             "receiver's, default) or shipped_following (a moving receiver's)")
    parser.add_argument("--test", action="store_true", help="shrink everything to seconds")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--ship", action="store_true",
                        help="then copy the run's best model, statistics and config into the package "
                             "(the shipped policy: handover_drake/rl/shipped/)")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> Path:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(argv)
    if args.batched is not None and args.batched < (0 if args.pipeline is not None else 1):
        raise ValueError(f"--batched needs N >= 1 (with --pipeline N >= 0), got {args.batched}")
    if args.pipeline is not None:
        path = rebuild_shipped(args.pipeline, args.batched, args.test, progress=not args.no_progress, argv=argv,
                               policy=args.policy, seed=args.seed)
        if args.ship:
            for written in ship_run(path, SHIPPED_POLICIES[args.policy]):
                print(f"shipped {written}")
        return path
    if args.resume is not None:
        if args.batched is not None:
            raise ValueError("--batched with --resume: a resumed run keeps its own vec env (its config.yml)")
        if args.seed is not None:
            raise ValueError("--seed with --resume: a resumed run keeps its own seed (its config.yml)")
        config = read_run_config(args.resume)
        run_dir = args.resume
    else:
        if args.preset in FINE_TUNING_PRESETS and args.init_from is None:
            raise ValueError(f"preset {args.preset} fine-tunes a run's policy: give --init-from RUN_DIR "
                             "(a run of the default preset, or shipped)")
        config = load_preset(args.preset, ENV_ID)
        if args.init_from is not None:
            config = config.replace(init_from=str(args.init_from))
        if args.test:
            config = test_config(config)
        run_dir = args.run_dir or Path("runs") / f"{ENV_ID}_{args.preset}_{time.strftime('%Y%m%d-%H%M%S')}"
    if args.batched is not None:
        config = batched_config(config, args.batched)
    overrides = {k: v for k, v in (("n_envs", args.n_envs), ("total_timesteps", args.total_timesteps)) if v}
    if args.seed is not None:
        overrides["seed"] = args.seed
    if overrides:
        config = config.replace(**overrides, total_episodes=0)
        if args.resume is not None:
            write_text_atomic(Path(run_dir) / "config.yml", config.to_yaml())
    path = train(config, run_dir, resume=args.resume is not None, progress_bar=not args.no_progress, argv=argv)
    if args.ship:
        for written in ship_run(run_dir, SHIPPED_POLICIES[args.policy]):
            print(f"shipped {written}")
    if args.test:
        print("--test: a smoke-test run of a few hundred steps; its policy is untrained, and evaluating it "
              "gives about 0 % success by design")
    return path


if __name__ == "__main__":
    run_command(main)
