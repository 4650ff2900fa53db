"""Why trials with a moving receiver fail: each regrasp's way to its new target, and where touches happen.

    python benchmarks/motion_failures.py [--run-dir shipped_following] [--trials 20] [--motions regrasp mixed]
        [--topologies wc wh ...] [--seed 0] [--shield MM | --no-shield] [--way-in MM] [--tiny]

Runs the evaluation's trials (``evaluation.protocol.run_trial``, kinematic fidelity, behind
the clearance shield of ``--shield``, default the headline protocol's) of the policy of
``--run-dir`` on ``--trials`` validation trials per topology from seed base ``--seed`` (never
the test range: this benchmark is for choosing) for each motion kind of ``--motions``, and
traces each trial step by step. Per change of grasp (from -> to; the robot holds the first
one's object), it prints: trials, the share whose object arrived in the new grasp's pose, how
far the target turned at the change (median deg), the share whose new target the arm reaches
with the held object (Drake's ``InverseKinematics`` on the Sawyer control plant, within 2 mm
and 0.02 rad, the hand ignored), the held object's clearance to the re-shaped hand at its new
target (median mm and the share below 0, where it overlaps the fingers;
``station.contacts.object_clearance``), then over the trials that did not arrive: the
simulated time left after the re-shaping, the distance (mm) and the largest orientation error
(rad) at the end (medians), and the share that came nearer the target after the re-shaping. Then per motion kind the touches (the robot or the object touching the hand) by
what the hand was doing (``hand.receiver_motion.ReceiverPath.phase_at``) and whether its grasp
had changed, and a one-line summary. ``--way-in``: how far back (mm) the held object goes before a
regrasp's new target (``HandoverEnvConfig.regrasp_way_in``; default the env's). ``--tiny``: one regrasp trial of wc (seconds).
"""

from __future__ import annotations

import argparse
import os
from collections import Counter, defaultdict

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
from pydrake.math import RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from handover_drake.control.twist_command import CONTROL_PERIOD
from handover_drake.evaluation.protocol import make_trial_env, run_trial
from handover_drake.evaluation.runner import EvaluationSettings
from handover_drake.geometry import pose_error
from handover_drake.hand.receiver_motion import MOTION_KINDS
from handover_drake.hand.topologies import TOPOLOGIES
from handover_drake.rl.config import read_run_config
from handover_drake.rl.run_folder import load_trained_policy
from handover_drake.trials.defaults import SHIELD_MARGIN
from handover_drake.trials.outcome import Status
from handover_drake.trials.seeds import seed_range, trial_seed
from handover_drake.tuning import REGRASP_WAY_IN

IK_POSITION_TOLERANCE = 0.002  # m
IK_ORIENTATION_TOLERANCE = 0.02  # rad


def reachable(backend, X_WT) -> bool:
    """Whether some arm joints within the limits put the held object at ``X_WT`` (from the
    arm's joints now, or from zero), the receiver's hand ignored."""
    plant = backend.control_plant
    ik = InverseKinematics(plant)
    frame, p = plant.GetFrameByName("held_object"), X_WT.translation()
    ik.AddPositionConstraint(frame, np.zeros(3), plant.world_frame(), p - IK_POSITION_TOLERANCE,
                             p + IK_POSITION_TOLERANCE)
    ik.AddOrientationConstraint(frame, RotationMatrix(), plant.world_frame(), X_WT.rotation(),
                                IK_ORIENTATION_TOLERANCE)
    for start in (backend.arm_positions, np.zeros(plant.num_positions())):
        ik.prog().SetInitialGuess(ik.q(), start)
        if Solve(ik.prog()).is_success():
            return True
    return False


def trace_trial(env, policy, seed: int) -> dict:
    """One evaluation trial from ``seed`` with its trace (module docstring). A regrasp's
    distances, angle and turn are to the new grasp's own target (``regrasp_target``), not to a
    backed-off one on the way in (``HandoverEnvConfig.regrasp_way_in``)."""
    handover, steps = env.unwrapped, []

    def on_step(step: int, info: dict) -> None:
        X_WT_new = handover.backend.regrasp_target
        steps.append((step * CONTROL_PERIOD, handover.backend.X_WT,
                      None if X_WT_new is None else pose_error(handover.backend.X_WO, X_WT_new)[0]))

    outcome = run_trial(env, policy, seed, on_step=on_step)
    path, backend = handover.path, handover.backend
    row = {"topology": outcome.topology, "status": outcome.status, "touched": outcome.touched,
           "time": outcome.sim_time, "arrived": outcome.regrasp_arrived,
           "phase": path.phase_at(outcome.sim_time) if path is not None else "still",
           "changed": path is not None and path.topology_at(outcome.sim_time) != outcome.topology}
    if row["arrived"] is not None:
        change, done = path.grasps[1][0], path.grasps[1][0] + path.reshape_duration
        X_WT_new = backend.regrasp_target
        before = [X for t, X, _ in steps if t < change]
        after = [d for t, _, d in steps if t >= done and d is not None]
        turned = before[-1].rotation().InvertAndCompose(X_WT_new.rotation()).ToAngleAxis().angle() if before else 0.0
        distance, orientation_error = pose_error(backend.X_WO, X_WT_new)
        row.update(new=path.grasps[1][1], left=outcome.sim_time - done, turned=np.degrees(turned),
                   reachable=reachable(backend, X_WT_new), clearance=backend.object_clearance(X_WT_new),
                   distance=distance, angle=float(np.max(np.abs(orientation_error))),
                   nearer=bool(after) and distance < after[0])
    return row


def regrasp_table(rows: list[dict]) -> list[str]:
    groups = defaultdict(list)
    for row in rows:
        if row["arrived"] is not None:
            groups[(row["topology"], row["new"])].append(row)
    lines = [f"{'change':<9} {'trials':>6} {'arrived':>8} {'turn deg':>8} {'IK ok':>6} {'clear mm':>8} {'< 0':>5} | "
             f"failures: {'left s':>6} {'mm':>6} {'rad':>5} {'nearer':>6}"]
    for (old, new), group in sorted(groups.items()):
        failed = [r for r in group if not r["arrived"]]

        def median(key, among):
            return float(np.median([r[key] for r in among])) if among else float("nan")

        nearer = float(np.mean([r["nearer"] for r in failed])) if failed else float("nan")
        lines.append(f"{old + '->' + new:<9} {len(group):>6} {np.mean([r['arrived'] for r in group]):>8.0%} "
                     f"{median('turned', group):>8.0f} {np.mean([r['reachable'] for r in group]):>6.0%} "
                     f"{1000 * median('clearance', group):>8.1f} {np.mean([r['clearance'] < 0 for r in group]):>5.0%} | "
                     f"{'':>9} {median('left', failed):>6.1f} {1000 * median('distance', failed):>6.1f} "
                     f"{median('angle', failed):>5.2f} {nearer:>6.0%}")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run-dir", default="shipped_following", help="the policy's run folder (default shipped_following)")
    parser.add_argument("--trials", type=int, default=20, help="trials per topology and motion (default 20)")
    parser.add_argument("--motions", nargs="+", default=["regrasp", "mixed"], choices=MOTION_KINDS,
                        help="the motion kinds (default regrasp mixed)")
    parser.add_argument("--topologies", nargs="+", default=list(TOPOLOGIES), choices=TOPOLOGIES,
                        help="topology codes (default: all)")
    parser.add_argument("--seed", type=int, default=0, help="seed base, in the validation range (default 0)")
    shield = parser.add_mutually_exclusive_group()
    shield.add_argument("--shield", type=float, metavar="MM", default=1000 * SHIELD_MARGIN,
                        help=f"the clearance shield's margin, mm (default {1000 * SHIELD_MARGIN:g})")
    shield.add_argument("--no-shield", action="store_true", help="without the clearance shield")
    parser.add_argument("--way-in", type=float, metavar="MM", default=1000 * REGRASP_WAY_IN,
                        help="how far back the held object goes before a regrasp's new target, mm "
                             f"(default {1000 * REGRASP_WAY_IN:g}; 0: straight in)")
    parser.add_argument("--tiny", action="store_true", help="one regrasp trial of wc (seconds)")
    args = parser.parse_args()
    if args.tiny:
        args.trials, args.motions, args.topologies = 1, ["regrasp"], ["wc"]
    if seed_range(args.seed, args.trials) != "validation":
        parser.error("--seed: this benchmark chooses, so it runs validation seeds only")
    shield_margin = None if args.no_shield else args.shield / 1000
    policy = load_trained_policy(args.run_dir)
    print(f"{policy.name}; kinematic fidelity; "
          f"{'no shield' if shield_margin is None else f'shield {1000 * shield_margin:g} mm'}; "
          f"regrasp way in {args.way_in:g} mm; validation seeds "
          f"from {args.seed}, {args.trials} trials x {len(args.topologies)} topologies per motion")
    summary = []
    for motion in args.motions:
        settings = EvaluationSettings(run_dir=args.run_dir, trials=args.trials, seed=args.seed, fidelity="kinematic",
                                      motion=motion, shield_margin=shield_margin).validated()
        config = settings.trial_env_config(read_run_config(settings.run_dir).env).replace(
            regrasp_way_in=args.way_in / 1000)
        rows = []
        for topology in args.topologies:
            env = make_trial_env(config.replace(topologies=[topology]))
            rows += [trace_trial(env, policy, trial_seed(args.seed, topology, i)) for i in range(args.trials)]
        success = np.mean([r["status"] == Status.SUCCESS for r in rows])
        touched = [r for r in rows if r["touched"]]
        print(f"\n{motion}: {len(rows)} trials, success {success:.1%}, touching {len(touched) / len(rows):.1%}")
        if any(r["arrived"] is not None for r in rows):
            print("\n".join(regrasp_table(rows)))
        places = Counter((r["phase"], "after a change of grasp" if r["changed"] else "same grasp") for r in touched)
        for (phase, grasp), count in sorted(places.items(), key=lambda item: -item[1]):
            print(f"  touches while {phase:<12} {grasp:<24} {count:>4}")
        arrived = [r["arrived"] for r in rows if r["arrived"] is not None]
        changed = sum(r["changed"] for r in touched)
        summary.append(f"{motion} success {success:.0%}, touching {len(touched) / len(rows):.0%} "
                       f"({changed} of {len(touched)} after a change of grasp)"
                       + (f", regrasp arrived {np.mean(arrived):.0%} of {len(arrived)}" if arrived else ""))
    print(f"summary ({policy.name}, validation): " + "; ".join(summary))


if __name__ == "__main__":
    main()
