"""The synthetic measurements behind issue 30's pre-registered settings (``preregistered_grasps.py``).

    .venv-vision/bin/python benchmarks/preregistration_evidence.py [--shared ../shared]
        [--keypoints-cache out/real_grasps/keypoints.npz] [--tiny]

No photo's label and no leave-one-source-out score enters: the photos give only the detector's
bone proportions (``angle_regression.detector_proportions`` of every found hand, label-free).
Printed, on synthetic hands only:

1. how far the detector's proportions move each feature set (the 32 ``gate_features`` and the
   18 angles of ``preregistered_grasps.angles_only``): per feature the mean |change| of the
   synthetic human grasps over the feature's sd, its maximum and mean over the features;
2. a regression on each feature set (``angle_variants.linear_on``, the synthetic grasps of
   ``angle_regression.synthetic_grasps`` equally weighted, no photo), trained with the human hands'
   proportions as generated or the detector's, on the validation persons
   (``training.train.VALIDATION_PERSON_SEEDS``, 10 persons each, ``PER_PERSON`` grasps per topology)
   as generated and drawn with the detector's proportions, and on the Schunk waiting hands of the
   validation habits (``VALIDATION_WAITING_SEED``);
3. the distance of ``preregistered_grasps.NeighbourDistance`` to the synthetic human grasps with the
   detector's proportions: how it separates synthetic gestures (``GESTURE_SEED``, a seed no training
   draws) from two validation seeds' grasps with those proportions (AUC, ties half), and the share of
   gestures above the grasps' ``1 - MAX_GRASP_UNCERTAIN`` quantile.

The last line is the summary. ``--tiny``: the first photos (``real_grasps.TINY_PHOTOS``), few
synthetic hands (checks that it runs, its figures mean nothing).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from angle_variants import linear_on
from grasp_accuracy import PER_PERSON
from preregistered_grasps import NeighbourDistance, angles_only, separation
from real_grasps import add_data_arguments, hands_or_exit, print_table

from handover_drake.grasp.gate import gate_features
from handover_drake.grasp.training import angle_regression as ar
from handover_drake.grasp.training.dataset import make_dataset
from handover_drake.grasp.training.gestures import synthesize_gestures
from handover_drake.grasp.training.real_training import MAX_GRASP_UNCERTAIN, real_hands_from_photos
from handover_drake.grasp.training.receiver_data import receiver_waiting_keypoints
from handover_drake.grasp.training.train import VALIDATION_PERSON_SEEDS, VALIDATION_WAITING_SEED

GESTURE_SEED = 7777
FEATURE_SETS: dict[str, Callable] = {"32 gate features": gate_features, "18 angles": angles_only}


def proportion_shift(features: Callable, keypoints: np.ndarray, factors: np.ndarray) -> tuple[float, float]:
    """(max, mean) over ``features`` of the mean |change| under ``reproportion`` by ``factors``, in sd of the
    feature on ``keypoints``."""
    before, after = features(keypoints), features(ar.reproportion(keypoints, factors))
    shift = np.abs(after - before).mean(axis=0) / (before.std(axis=0) + 1e-9)
    return float(shift.max()), float(shift.mean())


def validation_accuracy(features: Callable, synthetic: ar.SyntheticGrasps, factors: np.ndarray | None,
                        persons: list, detector: np.ndarray, schunk: tuple[np.ndarray, np.ndarray]) -> dict:
    """Top-1 of the regression on ``features`` trained on ``synthetic`` with the proportions ``factors`` (None: as
    generated), on ``persons`` as generated and drawn with the ``detector`` proportions, and on ``schunk``."""
    model = linear_on(features)(synthetic.with_proportions(factors).keypoints, synthetic.labels,
                                np.full(len(synthetic.labels), 1.0 / len(synthetic.labels)))
    right = lambda keypoints, labels: model.predict_proba(keypoints).argmax(axis=1) == labels  # noqa: E731
    return {"exact": float(np.mean(np.concatenate([right(d.keypoints, d.labels) for d in persons]))),
            "detector": float(np.mean(np.concatenate([right(ar.reproportion(d.keypoints, detector), d.labels)
                                                      for d in persons]))),
            "schunk": float(np.mean(right(*schunk)))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_data_arguments(parser)
    args = parser.parse_args(argv)
    records, hands = hands_or_exit(parser, args)
    real = real_hands_from_photos(records, hands)
    synthetic = ar.synthetic_grasps(10, waiting_per_class=5) if args.tiny else ar.synthetic_grasps()
    n_persons, n_schunk, n_gestures = (1, 5, 30) if args.tiny else (10, 50, 300)
    human = synthetic.keypoints[synthetic.human]
    factors = ar.detector_proportions(real.keypoints, human)
    print(f"detector proportions from {len(real)} found hands of {len(records)} photos (label-free); "
          f"{len(human)} synthetic human grasps", flush=True)
    shifts = {name: proportion_shift(f, human, factors) for name, f in FEATURE_SETS.items()}
    print_table("change under the detector's proportions (mean |change| / sd, per feature)",
                ["features", "max", "mean"], [[name, f"{m:.3f}", f"{a:.3f}"] for name, (m, a) in shifts.items()])
    persons = [make_dataset(PER_PERSON * n_persons, n_persons, seed) for seed in VALIDATION_PERSON_SEEDS]
    schunk = receiver_waiting_keypoints(n_schunk, VALIDATION_WAITING_SEED)
    accuracy = {(name, trained): validation_accuracy(f, synthetic, factors if trained == "detector" else None,
                                                     persons, factors, schunk)
                for name, f in FEATURE_SETS.items() for trained in ("exact", "detector")}
    print_table(f"regression on synthetic grasps only: validation persons ({len(VALIDATION_PERSON_SEEDS)} x "
                f"{n_persons}) and Schunk validation habits, top-1",
                ["features", "trained on proportions", "persons exact", "persons detector's", "Schunk"],
                [[name, trained, f"{a['exact']:.3f}", f"{a['detector']:.3f}", f"{a['schunk']:.3f}"]
                 for (name, trained), a in accuracy.items()])
    distance = NeighbourDistance(ar.reproportion(human, factors))
    grasps = distance(ar.reproportion(np.concatenate([d.keypoints for d in persons[:2]]), factors))
    gestures = distance(synthesize_gestures(n_gestures, np.random.default_rng(GESTURE_SEED)))
    auc = separation(gestures, grasps)
    declined = float(np.mean(gestures > np.quantile(grasps, 1.0 - MAX_GRASP_UNCERTAIN)))
    print(f"distance to the {len(human)} synthetic grasps: gestures vs validation grasps AUC {auc:.3f}; "
          f"above the grasps' {1 - MAX_GRASP_UNCERTAIN:.0%} quantile: gestures {declined:.0%}")
    angles, gate = accuracy[("18 angles", "exact")], accuracy[("32 gate features", "exact")]
    print(f"SUMMARY preregistration evidence (synthetic): detector proportions move the 32 features "
          f"{shifts['32 gate features'][1]:.3f} sd (max {shifts['32 gate features'][0]:.2f}), the 18 angles "
          f"{shifts['18 angles'][1]:.3f} sd; trained as generated, validation persons drawn with the detector's "
          f"proportions 32 features {gate['detector']:.3f} (as generated {gate['exact']:.3f}), 18 angles "
          f"{angles['detector']:.3f} ({angles['exact']:.3f}), Schunk {gate['schunk']:.3f} / {angles['schunk']:.3f}; "
          f"gestures AUC {auc:.2f}, {declined:.0%} declined")
    return 0


if __name__ == "__main__":
    sys.exit(main())
