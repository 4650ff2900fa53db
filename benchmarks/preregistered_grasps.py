"""Issue 30's three pre-registered settings for the photos' ``angles`` model, each scored once, leave-one-source-out.

    .venv-vision/bin/python benchmarks/preregistered_grasps.py [--shared ../shared] [--out out/preregistered_grasps]
        [--keypoints-cache out/real_grasps/keypoints.npz] [--tiny]

The settings were fixed in ``docs/results/grasp.md`` ("Pre-registered settings") before this
was first run; each fit is redone for every held-out source on the other sources only:

1. ``angles_only``: the shipped recipe (``angle_regression.training_set``) on 18 angles (the 15
   bend angles of ``gate_features`` and the thumb's azimuth and elevation and the spread), which
   do not change with the drawn bone lengths.
2. ``angles_ood``: the shipped ``angles`` probabilities; a hand is also uncertain when its
   :func:`neighbour_distance` to the fold's training grasp hands is above the ``1 -
   MAX_GRASP_UNCERTAIN`` quantile of the training sources' real grasp hands' distances, each of
   those scored without its own source (:func:`ood_threshold`).
3. ``angles_transferring``: the shipped recipe on the ``TRANSFERRING`` of the 32 features with the
   smallest real-vs-synthetic gap on the fold's training sources (:func:`transfer_gaps`).

Every setting keeps the grasp gate and the skeleton plausibility test of ``real_grasps.py``
(refitted per held-out source) and is scored by its ``score`` and ``risk_coverage`` beside the
shipped recipe (``angles``). Also printed: each setting fitted on all the photos on unseen
synthetic persons (k = 0) and the Schunk waiting hands of unseen habits (report only; the
station's camera keeps ``paper``), and ms per hand on one thread; then what the figures allow
(:func:`bounds`: the best threshold picked on the scored hands themselves, forced top-2, and the
operating point's rule at a 25 % floor) and how far out of source the gate's score and the distance
separate the ``none`` hands from the grasp hands (:func:`separation`). A setting is kept only if it
raises one of the three targets' figures without lowering another (:func:`keeps`); the last line
is the summary. ``--tiny``: the first photos (``real_grasps.TINY_PHOTOS``; their keypoints read from, or added
to, the full run's cache), few synthetic hands.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from angle_variants import FeatureLinear, linear_on, with_pose_angles
from grasp_accuracy import PER_PERSON, PERSON_SEED
from real_grasps import (
    _pct,
    add_data_arguments,
    angle_regression_loso,
    answers_predict_fn,
    hands_or_exit,
    plausibility_loso,
    print_table,
    risk_coverage,
    score,
    with_plausibility,
)

from handover_drake.grasp.gate import FEATURE_NAMES, gate_features
from handover_drake.grasp.real_photos import SURE
from handover_drake.grasp.training import angle_regression as ar
from handover_drake.grasp.training.dataset import make_dataset
from handover_drake.grasp.training.gate_training import leave_one_source_out_gate, synthetic_gate_hands
from handover_drake.grasp.training.real_training import MAX_GRASP_UNCERTAIN, RealHands, real_hands_from_photos
from handover_drake.grasp.training.receiver_data import WAITING_TEST_SEED, receiver_waiting_keypoints
from handover_drake.hand.topologies import TOPOLOGIES

BEND = [i for i, name in enumerate(FEATURE_NAMES) if "_bend_" in name]
NEIGHBOURS = 3
TRANSFERRING = 16
SETTINGS = ("angles_only", "angles_ood", "angles_transferring")


def angles_only(keypoints) -> np.ndarray:
    """(N, 18): the 15 bend angles of ``gate_features`` and the thumb's azimuth, elevation and the spread (rad)."""
    return with_pose_angles(keypoints)[:, BEND + [-3, -2, -1]]


def transfer_gaps(real_x: np.ndarray, real_labels: np.ndarray, synthetic_x: np.ndarray,
                  synthetic_labels: np.ndarray) -> np.ndarray:
    """(F,) per feature the mean over the real hands' topologies of |real median - synthetic median| / synthetic sd."""
    gaps = [np.abs(np.median(real_x[real_labels == k], axis=0) - np.median(synthetic_x[synthetic_labels == k], axis=0))
            / (synthetic_x[synthetic_labels == k].std(axis=0) + 1e-6) for k in np.unique(real_labels)]
    return np.mean(gaps, axis=0)


def transferring_features(real_keypoints, real_labels, synthetic: ar.SyntheticGrasps) -> Callable:
    """The 32 features restricted to the ``TRANSFERRING`` with the smallest :func:`transfer_gaps` of these hands."""
    human = synthetic.human
    gaps = transfer_gaps(gate_features(real_keypoints), np.asarray(real_labels),
                         gate_features(synthetic.keypoints[human]), synthetic.labels[human])
    keep = np.sort(np.argsort(gaps, kind="stable")[:TRANSFERRING])
    return lambda keypoints: gate_features(keypoints)[:, keep]


class NeighbourDistance:
    """Mean Euclidean distance of a hand's standardised 32 features to its ``NEIGHBOURS`` nearest reference hands."""

    def __init__(self, reference_keypoints: np.ndarray):
        x = gate_features(reference_keypoints)
        self.mean, self.scale = x.mean(axis=0), x.std(axis=0) + 1e-6
        self.reference = (x - self.mean) / self.scale

    def __call__(self, keypoints) -> np.ndarray:
        z = (gate_features(keypoints) - self.mean) / self.scale
        squared = (z ** 2).sum(axis=1)[:, None] + (self.reference ** 2).sum(axis=1)[None] - 2.0 * z @ self.reference.T
        distances = np.sqrt(np.maximum(squared, 0.0))
        return np.sort(distances, axis=1)[:, :NEIGHBOURS].mean(axis=1)


def neighbour_distance(real: RealHands, train: np.ndarray, grasp: np.ndarray,
                       synthetic: ar.SyntheticGrasps) -> NeighbourDistance:
    """The distance to the grasp hands of a fold: ``synthetic``'s human grasps with the detector's proportions of
    the hands ``train`` (label-free) and the real grasp hands among them (``grasp``)."""
    human = synthetic.keypoints[synthetic.human]
    factors = ar.detector_proportions(real.keypoints[train], human)
    return NeighbourDistance(np.concatenate([ar.reproportion(human, factors), real.keypoints[train & grasp]]))


def ood_threshold(real: RealHands, train: np.ndarray, grasp: np.ndarray, synthetic: ar.SyntheticGrasps) -> float:
    """The ``1 - MAX_GRASP_UNCERTAIN`` quantile of the distances of the real grasp hands among ``train``, each
    source's hands scored against the other training sources only (inf with fewer than two such sources)."""
    sources = np.array(real.sources)
    scores = []
    for source in sorted(set(sources[train & grasp].tolist())):
        inner = train & (sources != source)
        if (inner & grasp).any():
            scores.append(neighbour_distance(real, inner, grasp, synthetic)(
                real.keypoints[train & grasp & (sources == source)]))
    return float(np.quantile(np.concatenate(scores), 1.0 - MAX_GRASP_UNCERTAIN)) if len(scores) > 1 else np.inf


def loso_settings(real: RealHands, synthetic: ar.SyntheticGrasps
                  ) -> tuple[dict[str, dict[str, tuple[np.ndarray, bool]]], dict[str, np.ndarray]]:
    """({setting: {image: (probabilities (6,), uncertain)}} of every hand of ``real``, each source's by the setting
    fitted on the other sources (uncertain: the gate refitted likewise, and for ``angles_ood`` the distance);
    {"gate_score", "distance_over_threshold": (N,)} of every hand, out of source)."""
    grasp, labels = ar.grasp_labels(real)
    gate_score, gated = leave_one_source_out_gate(real, synthetic_gate_hands())
    ratio = np.empty(len(real))
    shipped = ar.leave_one_source_out_angles(real, synthetic)
    answers = {name: {} for name in SETTINGS}
    for _, held in real.source_folds():
        train, images = ~held & grasp, real.subset(held).images
        factors = ar.detector_proportions(real.keypoints[~held], synthetic.keypoints[synthetic.human])
        keypoints, y, w = ar.training_set(synthetic, real.keypoints[train], labels[train], factors)
        only = linear_on(angles_only)(keypoints, y, w)
        chosen = transferring_features(real.keypoints[train], labels[train], synthetic.with_proportions(factors))
        transferring = linear_on(chosen)(keypoints, y, w)
        distance = neighbour_distance(real, ~held, grasp, synthetic)(real.keypoints[held])
        threshold = ood_threshold(real, ~held, grasp, synthetic)
        far, ratio[held] = distance > threshold, distance / threshold
        for k, image in enumerate(images):
            gate = bool(gated[held][k])
            answers["angles_only"][image] = (only.predict_proba(real.keypoints[held][k:k + 1])[0], gate)
            answers["angles_transferring"][image] = (transferring.predict_proba(real.keypoints[held][k:k + 1])[0], gate)
            answers["angles_ood"][image] = (shipped[image], gate or bool(far[k]))
    return answers, {"gate_score": gate_score, "distance_over_threshold": ratio}


def separation(none_values: np.ndarray, grasp_values: np.ndarray) -> float:
    """P(a ``none`` hand's value > a grasp hand's), ties half: 0.5 is no separation (the AUC)."""
    difference = np.asarray(none_values)[:, None] - np.asarray(grasp_values)[None, :]
    return float(np.mean(difference > 0) + 0.5 * np.mean(difference == 0))


def bounds(metrics: dict) -> dict:
    """Figures of the sure grasp hands that no threshold rule chosen leave-one-source-out can beat: the best
    accuracy over the answered shares >= 50 % of the risk-coverage curve (the threshold picked on these same
    hands), and the forced top-2 accuracy."""
    curve = [c["accuracy"] for c in metrics["risk_coverage"]["curve"] if c["coverage"] >= 0.5 - 1e-12]
    rows = [r for r in metrics["per_photo"] if r["found"] and r["label"] != "none" and r["confidence"] in SURE]
    top2 = [r["label"] in sorted(r["probabilities"], key=r["probabilities"].get)[-2:] for r in rows]
    return {"best_at_half": max(curve) if curve else None, "top2": float(np.mean(top2)) if top2 else None}


def fitted_on_all(real: RealHands, synthetic: ar.SyntheticGrasps) -> dict[str, Callable]:
    """{setting: keypoints -> (probabilities, uncertain-by-distance)} fitted on every photo (for the synthetic
    figures and the timing; the gate is the shipped one's and is left out)."""
    grasp, labels = ar.grasp_labels(real)
    factors = ar.detector_proportions(real.keypoints, synthetic.keypoints[synthetic.human])
    keypoints, y, w = ar.training_set(synthetic, real.keypoints[grasp], labels[grasp], factors)
    every = np.ones(len(real), bool)
    shipped: FeatureLinear = linear_on(gate_features)(keypoints, y, w)
    only = linear_on(angles_only)(keypoints, y, w)
    transferring = linear_on(transferring_features(real.keypoints[grasp], labels[grasp],
                                                   synthetic.with_proportions(factors)))(keypoints, y, w)
    distance = neighbour_distance(real, every, grasp, synthetic)
    threshold = ood_threshold(real, every, grasp, synthetic)
    return {"angles": lambda k: (shipped.predict_proba(k), np.zeros(len(k), bool)),
            "angles_only": lambda k: (only.predict_proba(k), np.zeros(len(k), bool)),
            "angles_ood": lambda k: (shipped.predict_proba(k), distance(k) > threshold),
            "angles_transferring": lambda k: (transferring.predict_proba(k), np.zeros(len(k), bool))}


def figures(metrics: dict) -> dict:
    """The three targets' figures of a ``score`` run with its ``risk_coverage``."""
    op = metrics["risk_coverage"]["operating_point"]
    return {"sure_forced": metrics["accuracy"]["sure"]["strict"], "sure_n": metrics["accuracy"]["sure"]["n"],
            "answered_share": op["share_answered"], "answered_accuracy": op["accuracy_answered"],
            "none_uncertain": metrics["uncertain"]["none"], "grasp_uncertain": metrics["uncertain"]["grasp"]}


def keeps(candidate: dict, shipped: dict) -> bool:
    """Whether ``candidate`` raises one target's figure (forced sure; the operating point's accuracy, answering
    >= 50 %; none uncertain) and lowers none of them, against ``shipped`` (``figures``)."""
    def value(f, key):
        if key == "answered_accuracy" and (f["answered_share"] or 0.0) < 0.5:
            return -1.0
        return f[key] if f[key] is not None else -1.0

    keys = ("sure_forced", "answered_accuracy", "none_uncertain")
    deltas = [value(candidate, k) - value(shipped, k) for k in keys]
    return min(deltas) >= -1e-12 and max(deltas) > 1e-12


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_data_arguments(parser, out=Path("out/preregistered_grasps"))
    args = parser.parse_args(argv)
    records, hands = hands_or_exit(parser, args)
    real = real_hands_from_photos(records, hands)
    synthetic = ar.synthetic_grasps(10, waiting_per_class=5) if args.tiny else ar.synthetic_grasps()
    reasons = plausibility_loso(records, hands)
    print(f"{len(real)} found hands of {len(records)} photos, {len(set(real.sources))} sources; fitting each "
          f"setting per held-out source", flush=True)
    runs = {"angles": score(records, hands, with_plausibility(angle_regression_loso(records, hands), reasons, records,
                                                              hands))}
    settings, scores = loso_settings(real, synthetic)
    for name, answers in settings.items():
        predict = answers_predict_fn(answers, real)
        runs[name] = score(records, hands, with_plausibility(predict, reasons, records, hands))
    table = {}
    for name, metrics in runs.items():
        metrics["risk_coverage"] = risk_coverage(metrics)
        table[name] = {**figures(metrics), **bounds(metrics), "quarter": risk_coverage(metrics, min_share=0.25)[
            "operating_point"]}
    n_persons, n_schunk = (2, 2) if args.tiny else (10, 50)
    persons = make_dataset(PER_PERSON * n_persons, n_persons, PERSON_SEED)
    schunk, schunk_labels = receiver_waiting_keypoints(n_schunk, WAITING_TEST_SEED)
    hand = persons.keypoints[:1]
    for name, predict in fitted_on_all(real, synthetic).items():
        p_persons, u_persons = predict(persons.keypoints)
        p_schunk, u_schunk = predict(schunk)
        start = time.perf_counter()
        for _ in range(200):
            predict(hand)
        table[name].update(persons=float(np.mean(p_persons.argmax(1) == persons.labels)),
                           schunk=float(np.mean(p_schunk.argmax(1) == schunk_labels)),
                           persons_uncertain=float(np.mean(u_persons)), schunk_uncertain=float(np.mean(u_schunk)),
                           ms=1e3 * (time.perf_counter() - start) / 200)
    n = table["angles"]["sure_n"]
    print_table("pre-registered settings, leave-one-source-out (sure grasp hands; gate and plausibility test per fold)",
                ["setting", "sure forced (>= 60%)", "answered", "right of answered (>= 85%)", "none uncertain (>= 80%)",
                 "grasp uncertain", "persons k=0", "Schunk", "uncertain (persons/Schunk)", "ms/hand", "kept"],
                [[name, f"{_pct(f['sure_forced'])} ({round((f['sure_forced'] or 0) * n)}/{n})",
                  _pct(f["answered_share"]), _pct(f["answered_accuracy"]), _pct(f["none_uncertain"]),
                  _pct(f["grasp_uncertain"]), f"{f['persons']:.3f}", f"{f['schunk']:.3f}",
                  f"{f['persons_uncertain']:.2f}/{f['schunk_uncertain']:.2f}", f"{f['ms']:.3f}",
                  "shipped" if name == "angles" else "yes" if keeps(f, table["angles"]) else "no"]
                 for name, f in table.items()])
    print_table("what the figures allow (sure grasp hands; the first two are bounds chosen on the hands scored, "
                "not results)", ["setting", "best right of answered, any threshold, >= 50% answered", "forced top-2",
                                 "operating point if >= 25% answered (LOSO)"],
                [[name, _pct(f["best_at_half"]), _pct(f["top2"]),
                  f"{_pct(f['quarter']['accuracy_answered'])} right answering {_pct(f['quarter']['share_answered'])}"]
                 for name, f in table.items()])
    grasp = real.is_grasp
    confidence = {r.image: r.confidence for r in records}
    none_sure = ~grasp & np.array([confidence[image] in SURE for image in real.images], dtype=bool)
    separations = {"gate score": -scores["gate_score"],
                   "distance to the training grasps": scores["distance_over_threshold"]}
    print_table("how far out of source the `none` hands stand from the grasp hands (AUC; 0.5: not at all)",
                ["score", "all none vs grasp", "sure none vs grasp"],
                [[name, f"{separation(v[~grasp], v[grasp]):.2f}", f"{separation(v[none_sure], v[grasp]):.2f}"]
                 for name, v in separations.items()])
    for name in SETTINGS:
        table[name]["kept"] = keeps(table[name], table["angles"])
    kept = [name for name in SETTINGS if table[name]["kept"]]
    print(f"SUMMARY pre-registered grasp settings (leave-one-source-out, {len(records)} photos): " + "; ".join(
        f"{name} sure {_pct(f['sure_forced'])}, operating point {_pct(f['answered_accuracy'])} right answering "
        f"{_pct(f['answered_share'])}, none uncertain {_pct(f['none_uncertain'])}" for name, f in table.items())
        + f"; kept: {', '.join(kept) or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
