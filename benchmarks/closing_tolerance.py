"""How far from the target the receiver's hand still holds the object when it closes.

    python benchmarks/closing_tolerance.py [--topologies wt rp ...] [--receivers 12]
                                           [--offsets 0 4 8 12] [--direction X Y Z] [--seed 500]

For each topology and receiver (seeds ``seed + 1000 * index + i``, outside the
evaluation's 0-99), the arm is set by differential IK (``KinematicHandover``) so that the
object sits ``offset`` mm back from the estimated target along its approach direction
(or along ``--direction``, in the target frame T), then the dynamic station (scenario ``hydroelastic``, as the evaluation) starts there,
holds still 0.5 s and runs the closing check (``DynamicHandover.close_and_hold``: close,
release, 1 s). Counts held objects and placements touching the hand, per offset. Prints a table per
topology; the last line is a one-line summary.
"""

from __future__ import annotations

import argparse
import dataclasses
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from pydrake.math import RigidTransform  # noqa: E402

from handover_drake.envs.handover_env import HandoverEnv  # noqa: E402
from handover_drake.grasp.topologies import TOPOLOGIES, get_topology  # noqa: E402
from handover_drake.object_holds import approach_direction  # noqa: E402

PLACING_IK_ITERATIONS = 300
STILL_STEPS = 5  # 0.5 s


def held_from(kinematic: HandoverEnv, dynamic: HandoverEnv, seed: int, offset: float,
              direction_T=None) -> tuple[bool, bool]:
    """(held, touched) of the receiver of ``seed`` closing on the object ``offset`` (m)
    from the target along ``direction_T`` (default: back along the approach)."""
    kinematic.reset(seed=seed)
    backend = kinematic.backend
    topology = backend.station.scenario.topology
    if direction_T is None:
        u = approach_direction(get_topology(topology).object_name)
    else:
        u = np.asarray(direction_T, dtype=float) / np.linalg.norm(direction_T)
    backend.move_arm_toward(backend.X_WT @ RigidTransform(offset * u), PLACING_IK_ITERATIONS)
    dynamic.reset(seed=seed)
    dynamic.backend.reset(dataclasses.replace(dynamic.episode, sawyer_start=backend.arm_positions), "keypoints")
    touched = False
    for _ in range(STILL_STEPS):
        dynamic.backend.step(np.zeros(6))
        touched |= dynamic.backend.contact_count() > 0
    held, _ = dynamic.backend.close_and_hold()
    return bool(held), touched


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--topologies", nargs="+", default=list(TOPOLOGIES), choices=TOPOLOGIES)
    parser.add_argument("--receivers", type=int, default=12)
    parser.add_argument("--offsets", nargs="+", type=float, default=[0.0, 4.0, 8.0, 12.0], help="mm")
    parser.add_argument("--direction", nargs=3, type=float, help="offset direction in T (default: the approach)")
    parser.add_argument("--seed", type=int, default=500)
    args = parser.parse_args()
    print(f"{'topology':8s} " + " ".join(f"{f'{o:g} mm held (touched)':>22s}" for o in args.offsets))
    held_at = np.zeros(len(args.offsets))
    for topology in args.topologies:
        kinematic = HandoverEnv(fidelity="kinematic", topologies=(topology,), start_noise=0.0)
        dynamic = HandoverEnv(fidelity="dynamic", topologies=(topology,), start_noise=0.0,
                              scenario_name="hydroelastic")
        seeds = [args.seed + 1000 * TOPOLOGIES.index(topology) + i for i in range(args.receivers)]
        outcomes = np.array([[held_from(kinematic, dynamic, s, o / 1000.0, args.direction) for s in seeds] for o in args.offsets])
        held_at += outcomes[:, :, 0].sum(axis=1)
        print(f"{topology:8s} " + " ".join(f"{f'{int(h)}/{len(seeds)} ({int(t)})':>22s}"
                                           for h, t in outcomes.sum(axis=1)))
    total = len(args.topologies) * args.receivers
    print("summary: held " + ", ".join(f"{int(h)}/{total} at {o:g} mm" for h, o in zip(held_at, args.offsets))
          + " back from the target")


if __name__ == "__main__":
    main()
