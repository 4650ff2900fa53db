"""Evaluate a trained policy and the scripted baseline with the paper's protocol.

    python -m handover_drake.evaluate RUN_DIR [--trials 100] [--topologies wc wh ...]
                                      [--model best|final] [--seed 0] [--no-recording]
                                      [--workers 2] [--closing-gate 3] [--resume]
                                      [--rerun TOPOLOGY ...] [--shield MM] [--no-baseline]

For each topology, ``--trials`` seeded trials (trial i of topology t uses seed
``seed + 1000 * index(t) + i``: the same receivers, postures and starts for every
policy) in the dynamic fidelity. A trial: the policy acts until the object is within
the default tolerances (15 mm, 0.1 rad per axis) or the step limit, then keeps acting
until the object is within ``CLOSING_GATE`` of the target (the last stage of the authors'
placement, DESIGN.md §5; ``--closing-gate`` in mm), at most ``SETTLE_STEPS`` steps: the
receiver closes on the pose it is given, and a pinch does not hold an object a few millimetres short (the held
rate of a card placed 0 / 4 / 8 mm back along its approach: 12 / 3 / 0 of 12). Then, unless
the robot or the object has touched the human hand, the hand closes, the grasp weld
releases and the object must stay in the hand for 1 s
(``DynamicHandover.close_and_hold``). Status: SUCCESS, FAILURE_HUMAN_CONTACT,
FAILURE_OBJECT_DROP (reached but not held), FAILURE_TIMEOUT (not within the
tolerances at closing), FAILURE_SOLVER.

Writes into ``RUN_DIR/evaluation/`` (or ``--out``): ``results.json`` (every trial and
the summaries, atomically), ``success_vs_threshold.png`` (the sweep of DESIGN.md §5 on
the pose at closing, with the hold check and no contact), one Meshcat recording per
topology ``recording_<topology>.html`` (the policy's first trial); prints a table per
topology, policy and baseline side by side. While it runs, ``results.partial.json`` keeps
every finished job (``JOB_TRIALS`` trials of one topology and policy, written atomically);
an evaluation killed part-way (Ctrl-C, SIGTERM: its worker processes end with it) and run
again with the same arguments and ``--resume`` loses at most the jobs under way.
``--rerun TOPOLOGY ...`` runs a finished evaluation's trials of these topologies again (say,
after their targets changed), keeping every other trial of its ``results.json`` (the same
arguments otherwise), and rewrites the results, the plot and those recordings; a rerun
killed part-way goes on with ``--resume``.

``--shield MM`` runs both policies behind the clearance shield with that margin
(``systems.clearance_shield``: the commanded pose may close in on the receiver's hand only
by half the clearance left above the margin per step); without it, as the run trained.
``--no-baseline`` runs the trained policy's trials only (half the time), without the
scripted servo beside it.

``--fidelity kinematic`` runs the same trials in the training env's kinematic fidelity,
without the physical closing check (a trial then succeeds when the object reaches the
tolerances without touching the hand; no recordings): it separates what the policy
learned from the gap between the kinematic and the dynamic simulation.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from collections import Counter
from pathlib import Path
from typing import NamedTuple

import numpy as np

from handover_drake.envs.handover_env import HandoverEnv
from handover_drake.files import write_atomic_with, write_text_atomic
from handover_drake.grasp.topologies import TOPOLOGIES
from handover_drake.pose_error import within_tolerances
from handover_drake.systems.clearance_shield import ClearanceShield
from handover_drake.systems.ppo_policy_controller import (
    MODEL_FILES,
    ScriptedServo,
    load_trained_policy,
)
from handover_drake.systems.twist_command import CONTROL_PERIOD

SETTLE_STEPS = 20  # at most 2 s after the tolerances are first reached
JOB_TRIALS = 25  # trials per job: what a worker runs at once, and what a resumed evaluation may redo
PARTIAL_FILE = "results.partial.json"  # the finished jobs of an evaluation under way
CLOSING_GATE = 0.003  # m: the receiver's hand closes once the object is this close
# As the demo: the closing hand holds its objects more reliably with hydroelastic contact.
DEFAULT_SCENARIO = "hydroelastic"
POSITION_SWEEP = (0.003, 0.005, 0.007, 0.010, 0.015, 0.020, 0.030, 0.060)  # m, DESIGN.md §5
ORIENTATION_SWEEP = (0.05, 0.1, 0.2)  # rad per axis
SETTING_DEFAULTS = {"baseline": True}  # what results files written before a setting existed had


def trial_seed(seed: int, topology: str, trial: int) -> int:
    return seed + 1000 * TOPOLOGIES.index(topology) + trial


def run_trial(env: HandoverEnv, policy, seed: int, closing_gate: float = CLOSING_GATE) -> dict:
    """One trial in the dynamic ``env`` (terminate_on_success), the hand closing at
    ``closing_gate`` (m; module docstring); returns its record."""
    started = time.perf_counter()
    observation, info = env.reset(seed=seed)
    max_contacts, steps, done = 0, 0, False
    settle = 0
    while True:
        observation, _, terminated, truncated, info = env.step(policy.act(observation))
        steps += 1
        max_contacts = max(max_contacts, info["contact_count"])
        if (truncated and not terminated) or info["contacts_so_far"] > 0:
            break  # a touch of the human hand fails the trial whatever follows
        done = done or terminated
        if done:
            settle += 1
            if settle > SETTLE_STEPS or info["distance"] <= closing_gate:
                break
    record = {"topology": info["topology"], "seed": seed, "policy": policy.name, "steps": steps,
              "distance": info["distance"], "orientation_error": [float(v) for v in info["orientation_error"]],
              "max_contacts": int(max_contacts), "contacts_so_far": info["contacts_so_far"],
              "held": None, "hold_drift": None}
    if info["solver_failure"]:
        status = "FAILURE_SOLVER"
    elif info["contacts_so_far"] > 0:
        status = "FAILURE_HUMAN_CONTACT"
    elif not within_tolerances(info["distance"], info["orientation_error"]):
        status = "FAILURE_TIMEOUT"
    elif env.fidelity == "kinematic":
        status = "SUCCESS"
    else:
        try:
            held, drift = env.backend.close_and_hold()
        except RuntimeError:
            held, drift = False, float("nan")
        record.update(held=bool(held), hold_drift=drift)
        status = "SUCCESS" if held else "FAILURE_OBJECT_DROP"
    record.update(status=status, sim_time=steps * CONTROL_PERIOD, wall_time=time.perf_counter() - started)
    return record


def sweep_success(record: dict, position: float, orientation: float) -> bool:
    """Success of a trial at thresholds (position, orientation): no contact, the pose at
    closing within them and (where the closing ran) the object held."""
    if record["status"] in ("FAILURE_HUMAN_CONTACT", "FAILURE_SOLVER") or record["held"] is False:
        return False
    return within_tolerances(record["distance"], record["orientation_error"], position, orientation)


def summarize(records: list[dict]) -> dict:
    """Per policy and topology (and overall): success rate, contact rate, mean time, failures."""
    summary: dict = {}
    for policy in sorted({r["policy"] for r in records}):
        mine = [r for r in records if r["policy"] == policy]
        groups = {t: [r for r in mine if r["topology"] == t] for t in TOPOLOGIES}
        groups = {k: v for k, v in groups.items() if v}
        groups["overall"] = mine
        summary[policy] = {name: {
            "trials": len(group),
            "success_rate": float(np.mean([r["status"] == "SUCCESS" for r in group])),
            "contact_rate": float(np.mean([r["contacts_so_far"] > 0 for r in group])),
            "mean_time_s": float(np.mean([r["sim_time"] for r in group])),
            "failures": dict(Counter(r["status"] for r in group if r["status"] != "SUCCESS")),
        } for name, group in groups.items()}
    return summary


def sweep(records: list[dict]) -> dict:
    return {policy: {f"{p * 1000:g}mm_{r:g}rad": float(np.mean(
        [sweep_success(x, p, r) for x in records if x["policy"] == policy]))
        for p in POSITION_SWEEP for r in ORIENTATION_SWEEP}
        for policy in sorted({x["policy"] for x in records})}


def format_tables(summary: dict) -> str:
    policies = list(summary)
    lines = []
    for topology in [t for t in TOPOLOGIES if t in summary[policies[0]]] + ["overall"]:
        lines.append(f"topology {topology}")
        lines.append(f"  {'policy':<24} {'trials':>6} {'success':>8} {'contact':>8} {'time s':>7}  failures")
        for policy in policies:
            row = summary[policy][topology]
            failures = ", ".join(f"{k}={v}" for k, v in sorted(row["failures"].items())) or "-"
            lines.append(f"  {policy:<24} {row['trials']:>6} {row['success_rate']:>8.0%} "
                         f"{row['contact_rate']:>8.0%} {row['mean_time_s']:>7.1f}  {failures}")
    return "\n".join(lines)


def plot_sweep(records: list[dict], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for policy in sorted({x["policy"] for x in records}):
        for r, style in zip(ORIENTATION_SWEEP, ("-", "--", ":")):
            rates = [np.mean([sweep_success(x, p, r) for x in records if x["policy"] == policy])
                     for p in POSITION_SWEEP]
            ax.plot(np.array(POSITION_SWEEP) * 1000, rates, style, marker="o", label=f"{policy}, {r:g} rad")
    ax.set_xscale("log")
    ax.set_xticks([1000 * p for p in POSITION_SWEEP], [f"{1000 * p:g}" for p in POSITION_SWEEP])
    ax.minorticks_off()
    ax.set_xlabel("position threshold [mm]")
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    write_atomic_with(path, lambda tmp: fig.savefig(tmp, dpi=120))
    plt.close(fig)
    return path


def record_trial(meshcat, policy, topology: str, seed: int, env_kwargs: dict, path: Path,
                 closing_gate: float = CLOSING_GATE) -> dict:
    """Runs one trial recorded in ``meshcat`` and writes its static HTML to ``path``."""
    meshcat.Delete()
    meshcat.DeleteRecording()
    env = HandoverEnv(fidelity="dynamic", topologies=(topology,), terminate_on_success=True,
                      meshcat=meshcat, **env_kwargs)
    meshcat.StartRecording(set_visualizations_while_recording=False)
    record = run_trial(env, policy, seed, closing_gate)
    meshcat.StopRecording()
    meshcat.PublishRecording()
    write_text_atomic(path, meshcat.StaticHtml())
    return record


class TrialJob(NamedTuple):
    """The arguments of ``_run_trials``: one job of an evaluation (what a worker runs)."""

    run_dir: Path
    which: str
    policy_index: int
    topology: str
    indices: list[int]
    seed: int
    env_kwargs: dict
    fidelity: str
    closing_gate: float


def _policies(run_dir: Path, which: str, baseline: bool = True) -> list:
    return [load_trained_policy(run_dir, which)] + ([ScriptedServo()] if baseline else [])


def _setting(settings: dict, key: str):
    return settings.get(key, SETTING_DEFAULTS.get(key))


def _run_trials(run_dir: Path, which: str, policy_index: int, topology: str, indices: list[int], seed: int,
                env_kwargs: dict, fidelity: str = "dynamic", closing_gate: float = CLOSING_GATE) -> list[dict]:
    """The trials ``indices`` of one topology and one policy (a job, run in a worker process
    when ``workers`` > 1): each in the dynamic fidelity, from its seed."""
    policy = _policies(run_dir, which)[policy_index]
    env = HandoverEnv(fidelity=fidelity, topologies=(topology,), terminate_on_success=True, **env_kwargs)
    return [run_trial(env, policy, trial_seed(seed, topology, i), closing_gate) for i in indices]


def evaluate(run_dir: Path, trials: int = 100, topologies=TOPOLOGIES, which: str = "best", seed: int = 0,
             recordings: bool = True, out_dir: Path | None = None, progress: bool = True,
             workers: int = 1, fidelity: str = "dynamic", scenario: str = DEFAULT_SCENARIO,
             closing_gate: float = CLOSING_GATE, resume: bool = False, rerun=(),
             shield_margin: float | None = None, baseline: bool = True) -> dict:
    """Evaluates the run's policy and the scripted baseline; returns the results dict.
    ``workers`` processes share the trials (jobs of at most ``JOB_TRIALS`` trials of one
    topology and policy); the recorded trial (the policy's first of each topology) runs in
    this process. Each finished job is kept in ``PARTIAL_FILE`` (atomically); ``resume``
    takes the finished jobs from there (same settings only) and runs the rest; ``rerun``
    (topologies) takes them from ``results.json`` (same settings only) but for the trials
    of those topologies, and runs those. ``shield_margin`` (m) puts both policies behind the
    clearance shield (None: the run's own env setting); without ``baseline``, the scripted
    servo's trials are left out."""
    import multiprocessing

    from tqdm import tqdm

    from handover_drake.train import read_run_config

    recordings = recordings and fidelity == "dynamic"
    if trials < 1 or workers < 1:
        raise ValueError(f"--trials and --workers must be >= 1, got {trials} and {workers}")
    if closing_gate <= 0:
        raise ValueError(f"--closing-gate must be > 0, got {closing_gate}")
    if rerun and (resume or not set(rerun) <= set(topologies)):
        raise ValueError(f"--rerun {' '.join(rerun)}: give topologies among --topologies, without --resume "
                         "(an interrupted rerun goes on with --resume alone)")
    run_dir = Path(run_dir)
    config = read_run_config(run_dir)
    policies = _policies(run_dir, which, baseline)
    env_kwargs = {k: v for k, v in config.env_kwargs.items() if k not in ("fidelity", "topologies", "meshcat",
                                                                         "terminate_on_success",
                                                                         "terminate_on_contact",
                                                                         "near_start_fraction", "receiver_clearance")}
    if fidelity == "dynamic":
        env_kwargs["scenario_name"] = scenario
    if shield_margin is not None:
        ClearanceShield(margin=shield_margin)  # a bad margin is an error now, not in every job
        env_kwargs["shield_margin"] = shield_margin
    out_dir = Path(out_dir) if out_dir else run_dir / "evaluation"
    out_dir.mkdir(parents=True, exist_ok=True)
    settings = {"run_dir": str(run_dir), "model": which, "fidelity": fidelity, "trials_per_topology": trials,
                "seed": seed, "scenario": scenario if fidelity == "dynamic" else None, "closing_gate": closing_gate,
                "topologies": list(topologies), "recordings": recordings,
                "shield_margin": env_kwargs.get("shield_margin"), "baseline": baseline}
    partial = out_dir / PARTIAL_FILE
    keys, recorded, jobs = _plan_jobs(topologies, len(policies), trials, recordings,
                                      (run_dir, which), (seed, env_kwargs, fidelity, closing_gate))
    done = _finished_jobs(partial, settings) if resume else {}
    if rerun:
        kept = _jobs_of_results(out_dir / "results.json", settings, keys, jobs, [p.name for p in policies])
        done = {key: records for key, records in kept.items() if records[0]["topology"] not in rerun}

    def finished(key: str, records: list[dict]) -> None:
        done[key] = records
        write_text_atomic(partial, json.dumps({"settings": settings, "jobs": done}))
        bar.update(len(records))

    try:
        with tqdm(total=len(topologies) * trials * len(policies), disable=not progress, desc="trials",
                  initial=sum(len(records) for records in done.values())) as bar:
            if done:
                bar.write(f"resuming: {bar.n} trials kept from {out_dir / 'results.json' if rerun else partial}")
            to_record = {key: topology for key, topology in recorded.items() if key not in done}
            if to_record:
                from pydrake.geometry import Meshcat

                meshcat = Meshcat()
                for key, topology in to_record.items():
                    finished(key, [record_trial(meshcat, policies[0], topology, trial_seed(seed, topology, 0), env_kwargs,
                                                out_dir / f"recording_{topology}.html", closing_gate)])
            # the policy's jobs before the baseline's: an interrupted evaluation has the policy's figures first
            pending = sorted(((key, job) for key, job in jobs.items() if key not in done),
                             key=lambda keyed: keyed[1].policy_index)
            if workers == 1:
                for key, job in pending:
                    finished(key, _run_trials(*job))
            elif pending:
                # spawn, not fork: this process already runs Meshcat's and torch's threads. Leaving
                # the block (an error, Ctrl-C, SIGTERM via main) terminates the workers.
                with multiprocessing.get_context("spawn").Pool(min(workers, len(pending))) as pool:
                    for key, records in pool.imap_unordered(_run_job, pending):
                        finished(key, records)
    except (KeyboardInterrupt, SystemExit):
        kept = sum(len(records) for records in done.values())
        print(f"interrupted: {kept} finished trials kept in {partial}; run again with --resume to go on",
              file=sys.stderr)
        raise
    records = [r for key in keys for r in done[key]]
    summary = summarize(records)
    results = {**{k: v for k, v in settings.items() if k != "recordings"}, "summary": summary,
               "sweep": sweep(records), "trials": records}
    write_text_atomic(out_dir / "results.json", json.dumps(results, indent=1))
    partial.unlink(missing_ok=True)
    plot_sweep(records, out_dir / "success_vs_threshold.png")
    print(format_tables(summary))
    print(f"results -> {out_dir / 'results.json'}")
    return results


def _plan_jobs(topologies, num_policies: int, trials: int, recordings: bool, policy_args: tuple,
               trial_args: tuple) -> tuple[list[str], dict, dict]:
    """The evaluation's jobs: every key in the order of the results; key -> topology of the
    policy's recorded first trials (with ``recordings``); key -> the arguments of
    ``_run_trials`` (a TrialJob: ``policy_args``, the policy's index, the topology, at most
    ``JOB_TRIALS`` trial indices, ``trial_args``) of the other trials."""
    keys, recorded, jobs = [], {}, {}
    for topology in topologies:
        for index in range(num_policies):
            first = 1 if recordings and index == 0 else 0
            if first:
                keys.append(f"recording/{topology}")
                recorded[keys[-1]] = topology
            for start in range(first, trials, JOB_TRIALS):
                keys.append(f"{index}/{topology}/{start}")
                indices = list(range(start, min(start + JOB_TRIALS, trials)))
                jobs[keys[-1]] = TrialJob(*policy_args, index, topology, indices, *trial_args)
    return keys, recorded, jobs


def _jobs_of_results(path: Path, settings: dict, keys: list[str], jobs: dict, policy_names: list[str]) -> dict:
    """The jobs (key -> records, as ``_plan_jobs`` keys them) of the finished evaluation
    ``path`` (a results.json); FileNotFoundError / ValueError naming a missing file, one made
    with other settings or one whose trials are not those the settings plan."""
    if not path.is_file():
        raise FileNotFoundError(f"no finished evaluation to rerun: {path} not found")
    try:
        results = json.loads(path.read_text())
        trials = results["trials"]
    except (ValueError, KeyError, TypeError) as error:
        raise ValueError(f"corrupt results {path}: {error}") from None
    differing = sorted(k for k in settings if k != "recordings" and settings[k] != _setting(results, k))
    if differing:
        raise ValueError(f"results {path} were made with other settings ({', '.join(differing)}); "
                         "rerun with the same arguments")
    done, start = {}, 0
    for key in keys:
        job = jobs.get(key)
        planned = ([(0, key.split("/")[1], 0)] if job is None
                   else [(job.policy_index, job.topology, i) for i in job.indices])
        records = trials[start:start + len(planned)]
        start += len(planned)
        if [(r.get("policy"), r.get("topology"), r.get("seed")) for r in records] != [
                (policy_names[index], topology, trial_seed(settings["seed"], topology, i))
                for index, topology, i in planned]:
            raise ValueError(f"results {path} do not hold the trials of these settings (at {key})")
        done[key] = records
    if start != len(trials):
        raise ValueError(f"results {path} hold {len(trials)} trials, these settings plan {start}")
    return done


def _run_job(keyed_job: tuple) -> tuple[str, list[dict]]:
    key, job = keyed_job
    return key, _run_trials(*job)


def _finished_jobs(partial: Path, settings: dict) -> dict:
    """The finished jobs kept in ``partial`` by an evaluation with ``settings``; {} when
    there is no such file; ValueError for a corrupt file or one made with other settings."""
    if not partial.is_file():
        return {}
    try:
        kept = json.loads(partial.read_text())
        kept_settings, jobs = kept["settings"], kept["jobs"]
    except (ValueError, KeyError, TypeError) as error:
        raise ValueError(f"corrupt partial results {partial}: {error}; rerun without --resume") from None
    differing = sorted(k for k in settings.keys() | kept_settings.keys()
                       if _setting(settings, k) != _setting(kept_settings, k))
    if differing:
        raise ValueError(f"partial results {partial} were made with other settings ({', '.join(differing)}); "
                         "rerun with the same arguments, or without --resume to start over")
    return jobs


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="Evaluate a PPO run and the scripted baseline (dynamic fidelity).")
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--trials", type=int, default=100, help="trials per topology (default 100)")
    parser.add_argument("--topologies", nargs="+", default=list(TOPOLOGIES), choices=TOPOLOGIES)
    parser.add_argument("--model", choices=sorted(MODEL_FILES), default="best")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, help="output folder (default RUN_DIR/evaluation)")
    parser.add_argument("--no-recording", action="store_true")
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--workers", type=int, default=1, help="processes sharing the trials (default 1)")
    parser.add_argument("--fidelity", choices=("dynamic", "kinematic"), default="dynamic",
                        help="kinematic: the training env, no closing check (default dynamic)")
    parser.add_argument("--scenario", default=DEFAULT_SCENARIO,
                        help=f"named station scenario of the dynamic trials (default {DEFAULT_SCENARIO})")
    parser.add_argument("--closing-gate", type=float, default=1000 * CLOSING_GATE,
                        help=f"mm: the hand closes once the object is this close (default {1000 * CLOSING_GATE:g})")
    parser.add_argument("--resume", action="store_true",
                        help=f"keep the finished jobs of an interrupted evaluation ({PARTIAL_FILE}) and run the rest")
    parser.add_argument("--rerun", nargs="+", default=[], choices=TOPOLOGIES, metavar="TOPOLOGY",
                        help="run these topologies' trials of the finished evaluation (results.json) again, "
                             "keeping the others")
    parser.add_argument("--shield", type=float, metavar="MM",
                        help="run both policies behind the clearance shield with this margin (mm)")
    parser.add_argument("--no-baseline", action="store_true",
                        help="run the trained policy's trials only, without the scripted servo's")
    args = parser.parse_args(argv)
    return evaluate(args.run_dir, args.trials, args.topologies, args.model, args.seed,
                    not args.no_recording, args.out, not args.no_progress, args.workers, args.fidelity,
                    args.scenario, args.closing_gate / 1000, args.resume, tuple(args.rerun),
                    None if args.shield is None else args.shield / 1000, not args.no_baseline)


def _exit_on_sigterm(signum, frame):
    raise SystemExit(128 + signum)  # unwinds like Ctrl-C: the worker pool is terminated


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    try:
        main()
    except (ValueError, FileNotFoundError) as error:
        sys.exit(f"error: {error}")
