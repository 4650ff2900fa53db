"""PPO training throughput on HandoverDrake-v0 (kinematic): env steps per second of ``PPO.learn``.

    python benchmarks/train_speed.py [--steps 8192] [--repeats 1] [--envs 1 8] [--batched 64 ...]
        [--old-tree DIR] [--tiny]

The default preset's hyperparameters, rollouts of 1,024 steps however many envs share
them (``n_steps = 1024 / envs``; the batched env as ``train --batched N`` runs it, at least
``rl.config.MIN_SLOT_STEPS`` steps per slot: a longer rollout beyond 64 slots), one env
process and a new policy: for each number of envs in the training process (``vec_env:
dummy``; 8 is the default preset), and with ``--batched N`` for N slots of the batched env
(``vec_env: batched``, ``HandoverDrakeBatched``),
``PPO.learn`` over ``--steps`` steps (the batched env: at least 2 episodes of 100 steps
per slot), rollouts and updates together, without callbacks.
Station construction is excluded (the stations of all topologies are built first, and one
untimed rollout runs first). The dummy configurations run on ``--old-tree`` (a checkout of
older code, e.g. a git worktree, in a subprocess with it on PYTHONPATH; default: this
checkout), the batched ones on this checkout; one BLAS/torch thread each. With
``--repeats N`` each configuration is measured N times (taking turns) and the table gives
the median and the range, per wall second and per CPU second of the training process (one
thread: the rate other processes on a shared machine disturb least). ``--tiny``: one timed
rollout, to check that it runs (its figures mean nothing). Prints a table; the last line is a one-line summary (the medians).

``--wall default|pipeline`` compares instead the wall time of training from scratch,
taking turns: ``default``, the default preset (``python -m handover_drake.train`` on
``--old-tree``, then ``--batched N``, the first N given, default ``rl.pipeline.PIPELINE_BATCHED``,
on this checkout); ``pipeline``, the shipped policy's three stages (on the older code by
hand: default, then ``--preset clearance --init-from`` it, then ``--preset dynamic
--init-from`` that; on this checkout one ``train --pipeline ROOT --batched N``, each stage's
time from its printout). Each command is a fresh process (one thread), its run folders in a
temporary folder (``--keep DIR``: in DIR/old-K and DIR/new-K, for evaluating them);
``--repeats`` turns. Beside each stage's wall time, its CPU seconds (of every process of the
command, from /proc, looked at every half second; this checkout's stages split at the lines
the pipeline prints as each ends).
``--seeds S ...``: this checkout's side of a turn trains once per training seed, one after
another (the median over them). ``--concurrent`` runs the old and the new side of each turn
at the same time instead of in turn (where the two in turn do not fit the time: both then share the machine's load while
both run, and the CPU seconds are the steadier figure). ``--tiny`` does not run it (a
training takes minutes); ``--wall ... --test`` gives every command ``--test`` (a smoke run of
a few minutes).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

# One BLAS/OpenMP thread, as training runs (python -m handover_drake.train with OMP_NUM_THREADS=1).
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROLLOUT = 1024  # steps per PPO update, as the default preset
HERE = Path(__file__).resolve().parents[1]


def steps_per_second(vec_env: str, envs: int, steps: int) -> tuple[float, float]:
    """(PPO.learn's env steps per wall second, per CPU second of this process)."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    from handover_drake.rl import training
    from handover_drake.rl.config import load_preset
    from handover_drake.rl.training import _new_model, make_vec_env

    torch.set_num_threads(1)
    config = dataclasses.replace(load_preset("default"), n_envs=envs, vec_env=vec_env, n_steps=ROLLOUT // envs)
    if vec_env == "batched":  # as train --batched N: at least MIN_SLOT_STEPS steps per slot and rollout
        from handover_drake.rl.config import batched_config

        config = batched_config(config, envs)
    env = VecNormalize(make_vec_env(config, envs), gamma=config.gamma)
    try:
        for topology in config.env.topologies:  # build every station now, outside the timing
            env.env_method("backend_for", topology)
        with tempfile.TemporaryDirectory() as run_dir:
            model = _new_model(config, env, Path(run_dir))
            model.learn(total_timesteps=ROLLOUT)  # one untimed rollout and update
            before = model.num_timesteps
            # as train learns (the older code's train had no built_objects_frozen)
            frozen = getattr(training, "built_objects_frozen", contextlib.nullcontext)
            with frozen():
                started, cpu_started = time.perf_counter(), time.process_time()
                model.learn(total_timesteps=steps, reset_num_timesteps=False)
            done = model.num_timesteps - before
            return done / (time.perf_counter() - started), done / (time.process_time() - cpu_started)
    finally:
        env.close()


def in_tree(tree: str, envs: int, steps: int) -> tuple[float, float]:
    """``steps_per_second("dummy", envs, steps)`` with ``tree``'s code, in a subprocess."""
    environment = dict(os.environ, PYTHONPATH=str(Path(tree).resolve()), OMP_NUM_THREADS="1")
    result = subprocess.run([sys.executable, __file__, "--dummy-only", str(envs), "--steps", str(steps)],
                            env=environment, cwd=str(Path(tree).resolve()), capture_output=True, text=True,
                            check=False)
    if result.returncode != 0:
        raise RuntimeError(f"training in {tree} failed:\n{result.stderr[-2000:]}")
    wall, cpu = result.stdout.split()[-2:]
    return float(wall), float(cpu)


def _session_cpu(session: int, seen: dict) -> float:
    """CPU seconds (user + system) of the processes of ``session`` ever seen: ``seen`` {pid: its
    own CPU seconds at the last look} updated from /proc (a SubprocVecEnv's workers are children
    of multiprocessing's forkserver, which no wait of ours accounts)."""
    for entry in os.scandir("/proc"):
        if entry.name.isdigit():
            try:
                fields = Path(entry.path, "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:  # the process ended meanwhile
                continue
            if int(fields[3]) == session:  # stat's fields 6 (session), 14 and 15 (utime, stime)
                seen[int(entry.name)] = (int(fields[11]) + int(fields[12])) / CLOCK_TICKS
    return sum(seen.values())


CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
CPU_LOOK_SECONDS = 0.5  # how often _train looks at its processes' CPU times: at most this much of each is missed


def _train(tree: Path, arguments: list[str]) -> tuple[float, float, list[tuple[str, float]]]:
    """(wall seconds, CPU seconds of its processes, [(each line it printed, their CPU seconds by
    then)]) of ``python -m handover_drake.train ARGUMENTS`` on ``tree``'s code, in a session of
    its own (``_session_cpu``)."""
    environment = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
                       PYTHONUNBUFFERED="1")
    seen, lines, lock = {}, [], threading.Lock()
    with tempfile.TemporaryFile("w+") as err:
        started = time.perf_counter()
        process = subprocess.Popen([sys.executable, "-m", "handover_drake.train", *arguments, "--no-progress"],
                                   env=environment, cwd=str(tree), stdout=subprocess.PIPE, stderr=err, text=True,
                                   start_new_session=True)

        def read_lines() -> None:
            for line in process.stdout:
                with lock:
                    lines.append((line.rstrip("\n"), _session_cpu(process.pid, seen)))

        reader = threading.Thread(target=read_lines)
        reader.start()
        while process.poll() is None:
            with lock:
                _session_cpu(process.pid, seen)
            time.sleep(CPU_LOOK_SECONDS)
        wall = time.perf_counter() - started
        reader.join()
        if process.returncode != 0:
            err.seek(0)
            raise RuntimeError(f"train {' '.join(arguments)} on {tree} failed:\n{err.read()[-3000:]}")
    return wall, sum(seen.values()), lines


def old_run(tree: Path, what: str, folder: Path, test: bool) -> dict:
    """The older code's stages (``what``) in ``folder``: {stage: (wall, CPU seconds)}."""
    from handover_drake.rl.config import SHIPPED_NAME
    from handover_drake.rl.pipeline import PIPELINES

    extra = ["--test"] if test else []
    times, previous = {}, None
    for stage in PIPELINES[SHIPPED_NAME] if what == "pipeline" else ("default",):
        run_dir = folder / stage
        init = ["--init-from", str(previous)] if previous else []
        times[stage] = _train(tree, ["--preset", stage, "--run-dir", str(run_dir), *init, *extra])[:2]
        previous = run_dir
    return times


def new_run(what: str, folder: Path, batched: int, test: bool, seed: int | None = None) -> dict:
    """This checkout's stages (``what``) in ``folder`` on ``batched`` slots (training ``seed``,
    None: the presets'): {stage: (wall, CPU seconds)}, and the whole process's as ``(process)``."""
    extra = (["--test"] if test else []) + ([] if seed is None else ["--seed", str(seed)])
    if what == "default":
        return {"default": _train(HERE, ["--run-dir", str(folder / "default"), "--batched", str(batched), *extra])[:2]}
    wall, cpu, lines = _train(HERE, ["--pipeline", str(folder), "--batched", str(batched), *extra])
    from handover_drake.rl.pipeline import stage_times

    times, cpu_before = {}, 0.0
    for line, cpu_by_then in lines:  # a stage's CPU seconds: from the line before its own to its own
        for stage, stage_wall in stage_times(line).items():
            times[stage] = (stage_wall, cpu_by_then - cpu_before)
            cpu_before = cpu_by_then
    times["(process)"] = (wall, cpu)
    return times


def compare_walls(args) -> None:
    """``--wall``: the older code's and this checkout's training from scratch, taking turns
    (``--concurrent``: side by side)."""
    from handover_drake.rl.config import SHIPPED_NAME
    from handover_drake.rl.pipeline import PIPELINE_BATCHED, PIPELINES

    tree = Path(args.old_tree or HERE).resolve()
    batched = args.batched[0] if args.batched else PIPELINE_BATCHED[SHIPPED_NAME]
    totals = {"old": [], "new": []}

    seeds = args.seeds or [None]

    def run_side(side: str, turn: int, root: Path) -> None:
        for seed in seeds if side == "new" else [None]:
            folder = root / (f"{side}-{turn}" if seed is None else f"{side}-{turn}-seed{seed}")
            if folder.exists():
                raise FileExistsError(f"{folder} exists: give another --keep")
            folder.mkdir(parents=True)
            times = (old_run(tree, args.wall, folder, args.test) if side == "old"
                     else new_run(args.wall, folder, batched, args.test, seed))
            wall, cpu = (sum(v[i] for k, v in times.items() if k in PIPELINES[SHIPPED_NAME]) for i in (0, 1))
            totals[side].append((wall, cpu))
            label = f"{side} (seed {seed})" if seed is not None else side
            print(f"turn {turn + 1} {label}: " + ", ".join(f"{k} {w:.1f} s (CPU {c:.1f} s)" for k, (w, c) in times.items())
                  + f"; stages together {wall:.1f} s (CPU {cpu:.1f} s) -> {folder}", flush=True)

    with tempfile.TemporaryDirectory() as scratch:
        root = args.keep or Path(scratch)
        for turn in range(args.repeats):
            if args.concurrent:
                threads = [threading.Thread(target=run_side, args=(side, turn, root)) for side in ("old", "new")]
                for thread in threads:
                    thread.start()
                for thread in threads:
                    thread.join()
                if len(totals["old"]) <= turn or len(totals["new"]) < (turn + 1) * len(seeds):
                    raise RuntimeError("a side of the concurrent turn failed (above)")
            else:
                for side in ("old", "new"):
                    run_side(side, turn, root)
    (old_wall, old_cpu), (new_wall, new_cpu) = (np.median(np.array(totals[side]), axis=0) for side in ("old", "new"))
    mode = "side by side" if args.concurrent else "taking turns"
    seeds_said = f", training seeds {', '.join(map(str, seeds))} one after another" if args.seeds else ""
    print(f"old: {tree}; new: this checkout, --batched {batched}{seeds_said}; one thread per process; {mode}")
    print(f"{'code':>4} {'median s':>9} {'range':>15} {'median CPU s':>13}")
    for side, measured in totals.items():
        walls = [w for w, _ in measured]
        print(f"{side:>4} {np.median(walls):>9.1f} {f'{min(walls):.1f}-{max(walls):.1f}':>15} "
              f"{np.median([c for _, c in measured]):>13.1f}")
    print(f"summary ({args.repeats} turn(s) {mode}, {args.wall}, medians): wall old {old_wall:.1f} s, new "
          f"{new_wall:.1f} s, x{old_wall / new_wall:.2f}; CPU old {old_cpu:.1f} s, new {new_cpu:.1f} s, "
          f"x{old_cpu / new_cpu:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=8192, help="timed training steps per configuration")
    parser.add_argument("--repeats", type=int, default=1, help="measurements per configuration (median, range)")
    parser.add_argument("--envs", type=int, nargs="+", default=[1, 8], help="numbers of envs to compare (dummy)")
    parser.add_argument("--batched", type=int, nargs="+", default=[], metavar="N",
                        help="also the batched env with N slots")
    parser.add_argument("--old-tree", metavar="DIR", help="the checkout whose dummy-env training to time")
    parser.add_argument("--wall", choices=("default", "pipeline"),
                        help="compare the wall time of training from scratch instead (module docstring)")
    parser.add_argument("--seeds", type=int, nargs="+", metavar="SEED",
                        help="with --wall: this checkout's side trains with each of these seeds (--seed), one "
                             "after another in its turn; the older code's keeps its presets' seed")
    parser.add_argument("--concurrent", action="store_true",
                        help="with --wall: run each turn's old and new side at the same time (module docstring)")
    parser.add_argument("--keep", type=Path, metavar="DIR", help="with --wall: keep the run folders in DIR")
    parser.add_argument("--test", action="store_true", help="with --wall: every command with --test (minutes)")
    parser.add_argument("--dummy-only", type=int, metavar="ENVS", help=argparse.SUPPRESS)
    parser.add_argument("--tiny", action="store_true",
                        help=f"a smoke run of seconds (--steps {ROLLOUT}): checks that it runs, its figures mean nothing")
    args = parser.parse_args()
    if args.tiny:
        args.steps, args.repeats = ROLLOUT, 1
    if args.repeats < 1 or args.steps < ROLLOUT:
        parser.error(f"need --repeats >= 1 and --steps >= {ROLLOUT}")
    if args.wall:
        compare_walls(args)
        return
    if args.dummy_only:
        print(*steps_per_second("dummy", args.dummy_only, args.steps))
        return
    if any(n < 1 or ROLLOUT % n for n in args.envs + args.batched):
        parser.error(f"--envs, --batched: each a divisor of {ROLLOUT}, got {args.envs + args.batched}")
    from handover_drake.rl.config import MIN_SLOT_STEPS

    tree = args.old_tree or str(Path(__file__).resolve().parents[1])
    configurations = [("dummy", n) for n in args.envs] + [("batched", n) for n in args.batched]
    rates = {configuration: [] for configuration in configurations}
    for _ in range(args.repeats):
        for vec_env, envs in configurations:
            if vec_env == "dummy":
                rate = in_tree(tree, envs, args.steps)
            else:  # at least 2 episodes per slot, so that the resets count as in the dummy envs
                rate = steps_per_second(vec_env, envs, max(args.steps, -(-2 * 100 * envs // ROLLOUT) * ROLLOUT))
            rates[(vec_env, envs)].append(rate)
    print(f"dummy envs from {tree}; one thread per process, {args.repeats} turn(s); per CPU second: of the "
          "process, which other processes on a shared machine disturb far less")
    print(f"{'vec env':>8} {'envs':>4} {'n_steps':>7} {'steps/s':>9} {'range':>11} {'steps/CPU-s':>12} "
          f"{'min per 600k steps':>19}")
    medians = []
    for (vec_env, envs), measured in rates.items():
        wall, cpu = np.median(np.array(measured), axis=0)
        walls = [w for w, _ in measured]
        medians.append((vec_env, envs, wall, cpu))
        n_steps = ROLLOUT // envs if vec_env == "dummy" else max(MIN_SLOT_STEPS, ROLLOUT // envs)
        print(f"{vec_env:>8} {envs:>4} {n_steps:>7} {wall:>9.0f} {f'{min(walls):.0f}-{max(walls):.0f}':>11} "
              f"{cpu:>12.0f} {600000 / wall / 60:>19.1f}")
    base_wall, base_cpu = medians[0][2:]
    print(f"summary ({args.repeats} run(s), medians, PPO.learn steps/s wall / CPU): "
          + ", ".join(f"{vec_env} {envs}: {wall:.0f} / {cpu:.0f} ({wall / base_wall:.1f}x / {cpu / base_cpu:.1f}x)"
                      for vec_env, envs, wall, cpu in medians))

if __name__ == "__main__":
    main()
