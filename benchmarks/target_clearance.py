"""How often the estimated target itself touches the receiver's hand: a ceiling on success.

    python benchmarks/target_clearance.py [--trials 100] [--seed 0]

For the evaluation's seeded trials (``evaluate.trial_seed``: the same receivers and
postures), the target of paper eq. 1 is estimated from the receiver's keypoints; with
the object placed exactly there, the smallest signed distance to the Schunk hand is
measured (``KinematicHandover.object_clearance``). A trial whose target clearance is
<= 0 fails for any policy that brings the object to the exact target; one with a few
millimetres leaves little room for the arm's tracking error. Prints a table per topology;
the last line is a one-line summary.
"""

from __future__ import annotations

import argparse

import numpy as np

from handover_drake.envs.handover_env import HandoverEnv
from handover_drake.evaluate import trial_seed
from handover_drake.grasp.topologies import TOPOLOGIES


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(f"{'topology':8s} {'trials':>6s} {'touching':>9s} {'< 2 mm':>7s} {'p10 mm':>7s} {'median mm':>10s}")
    touching_all, total = 0, 0
    for topology in TOPOLOGIES:
        env = HandoverEnv(fidelity="kinematic", topologies=(topology,))  # every draw, as the evaluation
        clearances = []
        for trial in range(args.trials):
            env.reset(seed=trial_seed(args.seed, topology, trial))
            clearances.append(env.backend.object_clearance(env.backend.X_WT))
        c = np.asarray(clearances) * 1000.0
        touching = int(np.sum(c <= 0.0))
        touching_all, total = touching_all + touching, total + len(c)
        print(f"{topology:8s} {len(c):6d} {touching / len(c):9.0%} {np.mean(c < 2.0):7.0%} "
              f"{np.percentile(c, 10):7.1f} {np.median(c):10.1f}")
    print(f"summary: the estimated target touches the hand in {touching_all}/{total} trials "
          f"({touching_all / total:.1%}): success <= {1 - touching_all / total:.1%} for a policy that goes exactly there")


if __name__ == "__main__":
    main()
