"""The evaluation protocol: one trial, its record, and the tables and sweep of many.

A trial (``run_trial``): the policy acts until the object is within the default tolerances
(15 mm, 0.1 rad per axis) or the step limit, then keeps acting until the object is within
the closing gate of the target (``tuning.CLOSING_GATE``) while the receiver's hand moves no
faster than ``CLOSING_HAND_SPEED`` (a still receiver always), at most ``SETTLE_STEPS`` steps;
then, unless the robot or the object has touched the human hand, the hand closes, the grasp
weld releases and the object must stay in the hand for 1 s (the env's ``close_and_hold``,
``trials.closing``). Its record is a ``trials.outcome.TrialOutcome``, its status
``trials.outcome.classify``'s. In the kinematic fidelity there is no closing check.
The tables and the sweep read the records' JSON form (``TrialOutcome.as_record``).
The threshold sweep: position ``POSITION_SWEEP`` x orientation ``ORIENTATION_SWEEP``
on the pose at closing, with the hold check and no contact.
"""

from __future__ import annotations

import time
from collections import Counter
from pathlib import Path
from typing import Callable

import gymnasium as gym
import numpy as np

from handover_drake.control.twist_command import CONTROL_PERIOD
from handover_drake.files import write_atomic_with, write_text_atomic
from handover_drake.geometry import within_tolerances
from handover_drake.hand.topologies import TOPOLOGIES
from handover_drake.rl.env_config import HandoverEnvConfig
from handover_drake.rl.envs.registration import ENV_ID, MAX_EPISODE_STEPS
from handover_drake.station.framing import recording_html
from handover_drake.station.scenario import RECORDING_FPS
from handover_drake.trials.closing import TrialTiming
from handover_drake.trials.outcome import SETTLE_STEPS, Status, TrialOutcome, classify, regrasp_arrived
from handover_drake.tuning import CLOSING_GATE

CLOSING_HAND_SPEED = 0.05  # m/s: a receiver's hand moving faster is not closed on (drift and tremor are slower)
POSITION_SWEEP = (0.003, 0.005, 0.007, 0.010, 0.015, 0.020, 0.030, 0.060)  # m
ORIENTATION_SWEEP = (0.05, 0.1, 0.2)  # rad per axis


def make_trial_env(config: HandoverEnvConfig, meshcat=None) -> gym.Env:
    """The registered env of ``config`` ending at success, with the standard step limit."""
    return gym.make(ENV_ID, config=config.replace(terminate_on_success=True), meshcat=meshcat,
                    max_episode_steps=MAX_EPISODE_STEPS)


def run_trial(env: gym.Env, policy, seed: int, closing_gate: float = CLOSING_GATE,
              on_step: Callable[[int, dict], None] | None = None) -> TrialOutcome:
    """One trial of ``policy`` in ``env`` (``make_trial_env``) from ``seed``, the hand closing
    at ``closing_gate`` (m; module docstring); returns its outcome. ``on_step(steps, info)``,
    where given, sees each control step's ``info`` (a benchmark's trace of the trial)."""
    started = time.perf_counter()
    handover = env.unwrapped
    observation, info = env.reset(seed=seed)
    max_contacts, steps, done = info["contact_count"], 0, False
    settle = 0
    while True:
        observation, _, terminated, truncated, info = env.step(policy.act(observation))
        steps += 1
        if on_step is not None:
            on_step(steps, info)
        max_contacts = max(max_contacts, info["contact_count"])
        if (truncated and not terminated) or info["contacts_so_far"] > 0:
            break  # a touch of the human hand fails the trial whatever follows
        done = done or terminated
        if done:
            settle += 1
            if settle > SETTLE_STEPS or (info["distance"] <= closing_gate
                                         and info["target_speed"] <= CLOSING_HAND_SPEED):
                break
    within = within_tolerances(info["distance"], info["orientation_error"])
    touched = info["contacts_so_far"] > 0
    sim_time = steps * CONTROL_PERIOD
    hold = handover.close_and_hold() if within and not touched and not info["solver_failure"] else None
    status = classify(within_tolerances=within, touched=touched, solver_failure=info["solver_failure"],
                      ended=True, held=None if hold is None else hold.held)
    return TrialOutcome(info["topology"], status, info["distance"], info["orientation_error"], max_contacts,
                        held=None if hold is None else hold.held, hold_drift=None if hold is None else hold.drift,
                        steps=steps, sim_time=sim_time, seed=seed, policy=policy.name,
                        wall_time=time.perf_counter() - started,
                        regrasp_arrived=regrasp_arrived(handover.path, info["topology"], sim_time, within, touched))


def sweep_success(record: dict, position: float, orientation: float) -> bool:
    """Success of a trial at thresholds (position, orientation): no contact, the pose at
    closing within them and (where the closing ran) the object held."""
    if record["status"] in (Status.FAILURE_HUMAN_CONTACT, Status.FAILURE_SOLVER) or record["held"] is False:
        return False
    return within_tolerances(record["position_error"], record["orientation_error"], position, orientation)


def summarize(records: list[dict]) -> dict:
    """Per policy and topology (and overall): success rate, contact rate, mean time, time to
    handover (the mean time of the successful trials; None without one), failures, and the
    regrasp measure: trials whose grasp changed before the closing and the share of them whose
    object arrived in the new grasp's pose (``TrialOutcome.regrasp_arrived``; None without one)."""
    summary: dict = {}
    for policy in sorted({r["policy"] for r in records}):
        mine = [r for r in records if r["policy"] == policy]
        groups = {t: [r for r in mine if r["topology"] == t] for t in TOPOLOGIES}
        groups = {k: v for k, v in groups.items() if v}
        groups["overall"] = mine
        summary[policy] = {name: _figures(group) for name, group in groups.items()}
    return summary


def _figures(group: list[dict]) -> dict:
    successes = [r["sim_time"] for r in group if r["status"] == Status.SUCCESS]
    regrasps = [r["regrasp_arrived"] for r in group if r.get("regrasp_arrived") is not None]
    return {
        "trials": len(group),
        "success_rate": float(np.mean([r["status"] == Status.SUCCESS for r in group])),
        "contact_rate": float(np.mean([r["contacts_before_closing"] > 0 for r in group])),
        "mean_time_s": float(np.mean([r["sim_time"] for r in group])),
        "time_to_handover_s": float(np.mean(successes)) if successes else None,
        "failures": dict(Counter(r["status"] for r in group if r["status"] != Status.SUCCESS)),
        "regrasp_trials": len(regrasps),
        "regrasp_arrived_rate": float(np.mean(regrasps)) if regrasps else None,
    }


def sweep(records: list[dict]) -> dict:
    return {policy: {f"{p * 1000:g}mm_{r:g}rad": float(np.mean(
        [sweep_success(x, p, r) for x in records if x["policy"] == policy]))
        for p in POSITION_SWEEP for r in ORIENTATION_SWEEP}
        for policy in sorted({x["policy"] for x in records})}


def format_tables(summary: dict) -> str:
    """The tables of ``summarize``'s dict: per topology and overall, each policy's trials,
    success, contact, mean time, time to handover (``handover s``) and failures; then, where
    a receiver changed its grasp, the regrasp measure per policy."""
    policies = list(summary)
    lines = []
    for topology in [t for t in TOPOLOGIES if t in summary[policies[0]]] + ["overall"]:
        lines.append(f"topology {topology}")
        lines.append(f"  {'policy':<24} {'trials':>6} {'success':>8} {'contact':>8} {'time s':>7} {'handover s':>10}"
                     "  failures")
        for policy in policies:
            row = summary[policy][topology]
            failures = ", ".join(f"{k}={v}" for k, v in sorted(row["failures"].items())) or "-"
            handover = "-" if row.get("time_to_handover_s") is None else f"{row['time_to_handover_s']:.2f}"
            lines.append(f"  {policy:<24} {row['trials']:>6} {row['success_rate']:>8.0%} "
                         f"{row['contact_rate']:>8.0%} {row['mean_time_s']:>7.1f} {handover:>10}  {failures}")
    for policy in policies:
        overall = summary[policy]["overall"]
        if overall.get("regrasp_trials"):
            lines.append(f"regrasp, {policy}: the object arrived in the new grasp's pose in "
                         f"{overall['regrasp_arrived_rate']:.1%} of the {overall['regrasp_trials']} trials whose "
                         "grasp changed before the closing")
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


def record_trial(meshcat, policy, config: HandoverEnvConfig, seed: int, path: Path,
                 closing_gate: float = CLOSING_GATE) -> TrialOutcome:
    """Runs one trial of ``config`` (one topology, dynamic) recorded in ``meshcat`` and writes
    its static HTML to ``path``."""
    meshcat.Delete()
    meshcat.DeleteRecording()
    env = make_trial_env(config, meshcat)
    meshcat.StartRecording(frames_per_second=RECORDING_FPS, set_visualizations_while_recording=False)
    outcome = run_trial(env, policy, seed, closing_gate)
    meshcat.StopRecording()
    meshcat.PublishRecording()
    write_text_atomic(path, recording_html(meshcat, TrialTiming().recording_opening()))
    return outcome
