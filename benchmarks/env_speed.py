"""Env steps per second of HandoverDrake-v0 for each fidelity, with 1 and 2 processes.

    python benchmarks/env_speed.py [--steps 4000] [--dynamic-steps 100] [--repeats 1] [--shield MM]
        [--dynamic-scenarios NAME ...]
    python benchmarks/env_speed.py --batched 64 [256 ...] [--old-tree DIR] [--steps 4000] [--repeats 3] [--tiny]
    python benchmarks/env_speed.py --batched 1024 --profile [--steps 4000] [--tiny]

Random actions, episodes reset as they end (resets included, station construction
excluded: each process builds the stations of all topologies first). 2 processes = an SB3
SubprocVecEnv of 2 envs, steps counted over both. With ``--repeats N`` each configuration
is measured N times (fresh envs each time, the configurations taking turns) and the table
gives the median and the range: on a shared virtual machine one measurement can be off by
half. ``--shield MM`` adds the kinematic fidelity behind the clearance shield (1 process).
``--dynamic-scenarios`` adds the dynamic fidelity in these named station scenarios (1 and 2
processes each; e.g. ``hydroelastic fast_hydroelastic``), beside the default scenario's.
With 1 process the table also gives steps per CPU second of that process, which a busy
machine disturbs far less than the wall-clock rate.
Prints a table; the last line is a one-line summary (the medians).

``--batched N ...`` compares instead, on one core and taking turns, the kinematic single
env in one process (a DummyVecEnv of 1, as above) with the batched env
(``HandoverDrakeBatched``, N slots, random actions, at least 3 episodes per slot: resets included): the single env of
``--old-tree`` (a checkout of older code, e.g. a git worktree, run in a subprocess with it
on PYTHONPATH; default: this checkout), the batched env of this checkout, per wall second
and per CPU second of its process (one thread: the rate that five engineers' processes on
two shared cores disturb least). With ``--profile`` it prints instead where the batched env's
time goes (the CPU time of its parts per slot-step, ``PROFILED``; it runs on older code too,
``PYTHONPATH`` at that checkout). ``--tiny``: a few steps, to check that it runs (its figures
mean nothing).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

# One BLAS/OpenMP thread per process: with 2 cores, threaded small linear algebra in
# each env process costs more than it gains (measured: 1 process 1429 -> 2277 steps/s).
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def _make(fidelity: str, env_kwargs: dict):
    def factory():
        import gymnasium as gym

        import handover_drake  # noqa: F401
        from handover_drake.hand.topologies import TOPOLOGIES

        env = gym.make("HandoverDrake-v0", fidelity=fidelity, **env_kwargs)
        for topology in TOPOLOGIES:  # build every station now, outside the timing
            env.unwrapped.backend_for(topology)
        return env
    return factory


def steps_per_second(fidelity: str, env_kwargs: dict, processes: int, steps: int) -> tuple[float, float | None]:
    """(steps per wall second, steps per CPU second of this process: 1 process only, None with 2)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    factories = [_make(fidelity, env_kwargs) for _ in range(processes)]
    env = SubprocVecEnv(factories) if processes > 1 else DummyVecEnv(factories)
    try:
        env.seed(0)
        env.reset()
        rng = np.random.default_rng(0)
        started, cpu_started = time.perf_counter(), time.process_time()
        for _ in range(steps // processes):
            env.step(rng.uniform(-1, 1, (processes, 6)).astype(np.float32))
        done = (steps // processes) * processes
        cpu_rate = done / (time.process_time() - cpu_started) if processes == 1 else None
        return done / (time.perf_counter() - started), cpu_rate
    finally:
        env.close()


def batched_steps_per_second(slots: int, steps: int, reset_timers=None) -> tuple[float, float, int]:
    """(steps per wall second, per CPU second of this process, steps of each slot), all slots
    together, of the batched env of the default env config (``reset_timers`` called as the
    timing starts)."""
    from handover_drake.rl.env_config import HandoverEnvConfig
    from handover_drake.rl.envs.batched import make_batched_env
    from handover_drake.rl.envs.registration import MAX_EPISODE_STEPS

    env = make_batched_env(HandoverEnvConfig(fidelity="kinematic"), slots)
    try:
        for topology in env.config.topologies:  # build every station now, outside the timing
            env.get_attr("backend_for", [0])[0](topology)
        env.seed(0)
        env.reset()
        rng = np.random.default_rng(0)
        iterations = max(steps // slots, 3 * MAX_EPISODE_STEPS)  # at least 3 episodes per slot: resets included
        if reset_timers is not None:
            reset_timers()
        started, cpu_started = time.perf_counter(), time.process_time()
        for _ in range(iterations):
            env.step(rng.uniform(-1, 1, (slots, 6)).astype(np.float32))
        wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
        return iterations * slots / wall, iterations * slots / cpu, iterations
    finally:
        env.close()


# the batched env's parts that --profile times: (label, module, class or None, function); the
# draw is start_episode in code before draw_start
PROFILED = (("episode starts", "handover_drake.rl.envs.batched", "BatchedHandoverEnv", "_start"),
            ("  the draws (Drake: posture, target, arm)", "handover_drake.rl.envs.handover_env", "HandoverEnv",
             "draw_start"),
            ("  the draws (Drake: posture, target, arm)", "handover_drake.rl.envs.handover_env", "HandoverEnv",
             "start_episode"),
            ("    the targets (keypoints, eq. 1, refinement)", "handover_drake.rl.envs.kinematic", None,
             "receiver_target"),
            ("      the refinement", "handover_drake.station.receiver_target", None, "refined_object_pose"),
            ("Drake's contact queries (starts and steps)", "handover_drake.rl.envs.kinematic", "KinematicHandover",
             "contact_count"),
            ("twist", "handover_drake.rl.envs.batched", "BatchedHandoverEnv", "_integrate_twist"),
            ("arm (IK)", "handover_drake.rl.envs.batched", "BatchedHandoverEnv", "_move_arm"),
            ("contact bound and queries", "handover_drake.rl.envs.batched", "BatchedHandoverEnv", "_contact_counts"),
            ("observations, reward, info", "handover_drake.rl.envs.batched", "BatchedHandoverEnv", "_evaluate"))


def profile_batched(slots: int, steps: int) -> None:
    """Prints where the batched env's time goes: the CPU time of each of ``PROFILED`` (a timer
    around each call, nested parts inside their callers), microseconds per slot-step."""
    import importlib

    spent = {}

    def timed(label, function):
        def wrapper(*args, **kwargs):
            started = time.process_time()
            try:
                return function(*args, **kwargs)
            finally:
                total, calls = spent.get(label, (0.0, 0))
                spent[label] = (total + time.process_time() - started, calls + 1)
        return wrapper

    originals = []
    for label, module, owner, name in PROFILED:
        holder = importlib.import_module(module)
        holder = getattr(holder, owner) if owner else holder
        if hasattr(holder, name):
            originals.append((holder, name, getattr(holder, name)))
            setattr(holder, name, timed(label, getattr(holder, name)))
    try:
        _, cpu_rate, iterations = batched_steps_per_second(slots, steps, reset_timers=spent.clear)
    finally:
        for holder, name, function in originals:
            setattr(holder, name, function)
    print(f"CPU time of the batched env's parts, N={slots}, {iterations} steps of every slot (random actions), "
          "microseconds per slot-step (calls):")
    for label in dict.fromkeys(label for label, *_ in PROFILED):
        if label in spent:
            total, calls = spent[label]
            print(f"  {label:<48} {1e6 * total / (iterations * slots):7.2f}  {calls:>7}")
    print(f"summary: N={slots}, {1e6 / cpu_rate:.2f} us of CPU per slot-step in all ({cpu_rate:.0f} steps per CPU "
          "second, timers included)")


def single_in_tree(tree: str, steps: int) -> tuple[float, float]:
    """The kinematic single env's (steps per wall second, per CPU second) in 1 process, this
    script run on ``tree``'s code."""
    environment = dict(os.environ, PYTHONPATH=str(Path(tree).resolve()), OMP_NUM_THREADS="1")
    result = subprocess.run([sys.executable, __file__, "--single-only", "--steps", str(steps)], env=environment,
                            cwd=str(Path(tree).resolve()), capture_output=True, text=True, check=False)
    if result.returncode != 0:
        raise RuntimeError(f"single env in {tree} failed:\n{result.stderr[-2000:]}")
    wall, cpu = result.stdout.split()[-2:]
    return float(wall), float(cpu)


def compare_batched(args) -> None:
    tree = args.old_tree or str(Path(__file__).resolve().parents[1])
    names = ["single (old)" if args.old_tree else "single"] + [f"batched N={n}" for n in args.batched]
    rates = {name: [] for name in names}  # (wall, CPU) per turn
    for _ in range(args.repeats):
        rates[names[0]].append(single_in_tree(tree, args.steps))
        for n, name in zip(args.batched, names[1:]):
            rates[name].append(batched_steps_per_second(n, args.steps * 4)[:2])
    median = {name: np.median(np.array(measured), axis=0) for name, measured in rates.items()}
    base_wall, base_cpu = median[names[0]]
    print(f"single env from {tree}; one core (OMP_NUM_THREADS=1), {args.repeats} turn(s); per CPU second: "
          "of the process, which other processes on a shared machine disturb far less")
    print(f"{'env':<16} {'steps/s':>9} {'range':>13} {'x single':>9} {'steps/CPU-s':>12} {'x single':>9}")
    for name, measured in rates.items():
        walls = [wall for wall, _ in measured]
        wall, cpu = median[name]
        print(f"{name:<16} {wall:>9.0f} {f'{min(walls):.0f}-{max(walls):.0f}':>13} {wall / base_wall:>9.1f} "
              f"{cpu:>12.0f} {cpu / base_cpu:>9.1f}")
    best = max(names[1:], key=lambda name: median[name][1])
    print(f"summary ({args.repeats} turn(s), medians, wall / CPU): {names[0]} {base_wall:.0f} / {base_cpu:.0f} steps/s, "
          + ", ".join(f"{name} {median[name][0]:.0f} / {median[name][1]:.0f} "
                      f"({median[name][0] / base_wall:.1f}x / {median[name][1] / base_cpu:.1f}x)" for name in names[1:])
          + f"; best {best}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4000, help="kinematic steps per configuration")
    parser.add_argument("--dynamic-steps", type=int, default=100, help="dynamic steps per configuration")
    parser.add_argument("--repeats", type=int, default=1, help="measurements per configuration (median, range)")
    parser.add_argument("--shield", type=float, metavar="MM", help="also the kinematic env behind the clearance shield")
    parser.add_argument("--dynamic-scenarios", nargs="+", default=[], metavar="NAME",
                        help="also the dynamic env in these named station scenarios")
    parser.add_argument("--batched", type=int, nargs="+", metavar="N",
                        help="compare the batched env of N slots with the single env instead (module docstring)")
    parser.add_argument("--old-tree", metavar="DIR", help="with --batched: the checkout whose single env to time")
    parser.add_argument("--profile", action="store_true",
                        help="with --batched: where the batched env's time goes instead (each N)")
    parser.add_argument("--single-only", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--tiny", action="store_true",
                        help="a smoke run of seconds (20 kinematic and 3 dynamic steps; with --batched 300 steps "
                             "of each batch): checks that it runs, its figures mean nothing")
    args = parser.parse_args()
    if args.tiny:
        args.steps, args.dynamic_steps, args.repeats = 20, 3, 1
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1, got {args.repeats}")
    if args.single_only:
        print(*steps_per_second("kinematic", {}, 1, args.steps))
        return
    if args.batched:
        if min(args.batched) < 1:
            parser.error(f"--batched: N >= 1, got {args.batched}")
        if args.profile:
            for slots in args.batched:
                profile_batched(slots, args.steps * 4)
        else:
            compare_batched(args)
        return
    # (name, fidelity, processes, steps, env keywords as sorted pairs)
    configurations = [(fidelity, fidelity, processes, steps, ())
                      for fidelity, steps in (("kinematic", args.steps), ("dynamic", args.dynamic_steps))
                      for processes in (1, 2)]
    configurations += [(f"dynamic {scenario}", "dynamic", processes, args.dynamic_steps,
                        (("scenario_name", scenario),))
                       for scenario in args.dynamic_scenarios for processes in (1, 2)]
    if args.shield is not None:
        configurations.append(("kinematic+shield", "kinematic", 1, args.steps, (("shield_margin", args.shield / 1000),)))
    rates = {configuration: [] for configuration in configurations}
    cpu_rates = {configuration: [] for configuration in configurations}
    for _ in range(args.repeats):
        for configuration in configurations:
            _, fidelity, processes, steps, env_kwargs = configuration
            rate, cpu_rate = steps_per_second(fidelity, dict(env_kwargs), processes, steps)
            rates[configuration].append(rate)
            if cpu_rate is not None:
                cpu_rates[configuration].append(cpu_rate)
    width = max(16, *(len(name) for name, *_ in configurations))
    print(f"{'fidelity':<{width}} {'processes':>9} {'steps/s':>9} {'range':>11} {'per process':>12} {'steps/CPU-s':>12}")
    medians = []
    for configuration, measured in rates.items():
        name, _, processes, _, _ = configuration
        median = float(np.median(measured))
        medians.append((name, processes, median))
        spread = f"{min(measured):.0f}-{max(measured):.0f}"
        cpu = f"{np.median(cpu_rates[configuration]):.0f}" if cpu_rates[configuration] else "-"
        print(f"{name:<{width}} {processes:>9} {median:>9.0f} {spread:>11} {median / processes:>12.0f} {cpu:>12}")
    print(f"summary ({args.repeats} run(s), medians): "
          + ", ".join(f"{f} x{p}: {r:.0f} steps/s" for f, p, r in medians))


if __name__ == "__main__":
    main()
