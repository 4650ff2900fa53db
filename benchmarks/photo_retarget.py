"""Retargeting real photos' hands to the Schunk SVH (``hand.retarget.retarget_to_schunk``).

    .venv-vision/bin/python benchmarks/photo_retarget.py [--shared ../shared] [--out out/photo_retarget]
        [--keypoints-cache out/real_grasps/keypoints.npz] [--synthetic N]

Photos: every photo of ``real_grasps/labels.json`` (which includes ``real_hands``), with
MediaPipe's keypoints through ``real_grasps.py``'s loader and cache (left hands
mirrored; a hand the classifier's keypoint validation rejects counts as not found).
Each found hand is retargeted; scored: the fingertip residual (mm, after scaling to the
SVH) per photo, its median and 90th percentile over all fingertips of all found hands,
and whether the shipped classifier (``GraspClassifier.load_default``) gives the posed
SVH's keypoints the same topology (argmax) as the photo's, over the photos whose hand is
found and whose topology it recognises (not "uncertain").

Before the photos, two checks that need no photo (``--synthetic`` N per topology, 0 to
skip): the SVH's own keypoints at random postures, scaled by 1.3 and turned by a random
rotation, retargeted back (keypoint error, joint error); and synthetic human hands of a
seed the method's choices were not made on (``grasp.training.synthesis``, 2 mm
observation noise): fingertip residual and the same-topology share. Writes
``results.json`` into ``--out``; the last printed line is a one-line summary.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from real_grasps import SetupError, add_data_arguments, load_hands, print_table

from handover_drake.files import write_text_atomic
from handover_drake.grasp import TOPOLOGIES
from handover_drake.grasp.classifier import GraspClassifier
from handover_drake.grasp.training.synthesis import (
    random_rotations,
    sample_persons,
    synthesize_grasps,
)
from handover_drake.grasp.validation import validate_keypoints
from handover_drake.hand.retarget import retarget_to_schunk
from handover_drake.hand.schunk import SCHUNK_LOWER, SCHUNK_UPPER, SchunkKinematics

SYNTHETIC_SEED = 7  # not the seed the scaling and the weights were chosen on
SELF_SCALE = 1.3
TIP_NAMES = ("thumb", "index", "middle", "ring", "little")


def _mm(x) -> str:
    return "-" if x is None else f"{1e3 * x:.1f}"


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.0f}%"


def _stats(tips: np.ndarray) -> dict:
    """Median and p90 (m) over all fingertips of (N, 5) residuals, and per finger medians."""
    if tips.size == 0:
        return {"median_m": None, "p90_m": None, "per_finger_median_m": None}
    return {"median_m": float(np.median(tips)), "p90_m": float(np.percentile(tips, 90)),
            "per_finger_median_m": dict(zip(TIP_NAMES, np.median(tips, axis=0).tolist()))}


def self_check(n: int, rng: np.random.Generator) -> dict:
    """The SVH's keypoints at ``n`` random postures, scaled and rotated, retargeted back."""
    kinematics = SchunkKinematics()
    q_true = rng.uniform(SCHUNK_LOWER, SCHUNK_UPPER, (n, len(SCHUNK_LOWER)))
    rotations = random_rotations(n, rng)
    keypoint_error, joint_error = [], []
    for q, R in zip(q_true, rotations):
        keypoints = SELF_SCALE * kinematics.keypoints(q) @ R.T + rng.uniform(-0.5, 0.5, 3)
        result = retarget_to_schunk(keypoints)
        keypoint_error.append(np.linalg.norm(result.keypoints - kinematics.keypoints(q), axis=1).max())
        joint_error.append(np.abs(result.q - q).max())
    return {"postures": n, "max_keypoint_error_m": {"median": float(np.median(keypoint_error)),
                                                    "max": float(np.max(keypoint_error))},
            "max_joint_error_rad": {"median": float(np.median(joint_error)), "max": float(np.max(joint_error))}}


def synthetic_check(per_topology: int, classifier: GraspClassifier, rng: np.random.Generator) -> dict:
    """Synthetic human hands: fingertip residual, and the posed SVH's topology against the hand's."""
    labels = np.repeat(np.arange(len(TOPOLOGIES)), per_topology)
    persons = sample_persons(per_topology, rng)
    samples = synthesize_grasps(labels, np.tile(np.arange(per_topology), len(TOPOLOGIES)), persons, rng,
                                obs_noise_m=0.002)
    results = [retarget_to_schunk(k) for k in samples.keypoints]
    hand = classifier.predict_proba(samples.keypoints).argmax(axis=1)
    posed = classifier.predict_proba(np.array([r.keypoints for r in results])).argmax(axis=1)
    return {"hands": len(labels), **_stats(np.array([r.fingertip_residual_m for r in results])),
            "same_topology": float(np.mean(posed == hand)), "posed_matches_label": float(np.mean(posed == labels)),
            "hand_matches_label": float(np.mean(hand == labels))}


def photo_rows(records, hands, classifier: GraspClassifier) -> list[dict]:
    """One row per photo: the photo's and the posed SVH's topology, the residuals, the time."""
    rows = []
    for record in records:
        row = {"image": record.image, "source": record.source, "label": record.label, "found": False}
        rows.append(row)
        hand = hands[record.image]
        if not hand.found:
            continue
        try:
            keypoints = validate_keypoints(hand.right_hand())
        except ValueError as exc:
            row["rejected"] = str(exc)
            continue
        start = time.perf_counter()
        result = retarget_to_schunk(keypoints)
        seconds = time.perf_counter() - start
        _, probabilities, uncertain = classifier.classify(np.array([keypoints, result.keypoints]))
        row.update(found=True, handedness=hand.handedness, seconds=seconds, scale=result.scale,
                   q=result.q.tolist(), fingertip_residual_m=result.fingertip_residual_m.tolist(),
                   residual_per_keypoint_m=result.residual_per_keypoint_m.tolist(),
                   photo_topology=TOPOLOGIES[int(probabilities[0].argmax())], photo_uncertain=bool(uncertain[0]),
                   posed_topology=TOPOLOGIES[int(probabilities[1].argmax())], posed_uncertain=bool(uncertain[1]),
                   photo_p=float(probabilities[0].max()), posed_p=float(probabilities[1].max()))
        row["same_topology"] = row["photo_topology"] == row["posed_topology"]
    return rows


def photo_metrics(rows: list[dict]) -> dict:
    """Totals over the rows of ``photo_rows``."""
    found = [r for r in rows if r["found"]]
    recognised = [r for r in found if not r["photo_uncertain"]]
    grasp = [r for r in recognised if r["label"] != "none"]
    share = (lambda rs: float(np.mean([r["same_topology"] for r in rs])) if rs else None)
    return {"photos": len(rows), "found": len(found), "recognised": len(recognised),
            **_stats(np.array([r["fingertip_residual_m"] for r in found]).reshape(-1, 5)),
            "same_topology_recognised": share(recognised), "same_topology_recognised_grasp_labels": share(grasp),
            "grasp_labelled_recognised": len(grasp), "same_topology_found": share(found),
            "seconds_per_retarget": {"median": float(np.median([r["seconds"] for r in found])) if found else None,
                                     "max": float(np.max([r["seconds"] for r in found])) if found else None}}


def print_photos(rows: list[dict], metrics: dict) -> None:
    """The per-photo table and the totals."""
    print_table("photos (found hands; residuals in mm after scaling; topology argmax, '?' = uncertain)",
                ["image", "label", "photo", "posed SVH", "same", "scale", *TIP_NAMES, "ms"],
                [[Path(r["image"]).name, r["label"], r["photo_topology"] + "?" * r["photo_uncertain"],
                  r["posed_topology"] + "?" * r["posed_uncertain"], "yes" if r["same_topology"] else "no",
                  f"{r['scale']:.2f}", *[_mm(x) for x in r["fingertip_residual_m"]], f"{1e3 * r['seconds']:.0f}"]
                 for r in rows if r["found"]])
    m = metrics
    print_table("photos, totals", ["measure", "value"], [
        ["photos / hands found / topology recognised", f"{m['photos']} / {m['found']} / {m['recognised']}"],
        ["fingertip residual median / p90 (mm)", f"{_mm(m['median_m'])} / {_mm(m['p90_m'])}"],
        ["per finger median (mm) thumb..little",
         " ".join(_mm(v) for v in (m["per_finger_median_m"] or {}).values())],
        ["same topology, recognised photos", f"{_pct(m['same_topology_recognised'])} of {m['recognised']}"],
        ["same topology, recognised with a grasp label",
         f"{_pct(m['same_topology_recognised_grasp_labels'])} of {m['grasp_labelled_recognised']}"],
        ["same topology, all found hands", f"{_pct(m['same_topology_found'])} of {m['found']}"],
        ["seconds per retarget median / max",
         f"{m['seconds_per_retarget']['median']:.3f} / {m['seconds_per_retarget']['max']:.3f}" if m["found"] else "-"],
    ])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_data_arguments(parser)
    parser.set_defaults(out=Path("out/photo_retarget"), keypoints_cache=Path("out/real_grasps/keypoints.npz"))
    parser.add_argument("--synthetic", type=int, default=10,
                        help="synthetic hands per topology and SVH self-checks / 3 (0: photos only; default 10)")
    args = parser.parse_args(argv)
    if args.synthetic < 0:
        parser.error(f"--synthetic must be >= 0, got {args.synthetic}")
    try:
        records, hands = load_hands(args)
    except (SetupError, FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    classifier = GraspClassifier.load_default()
    results: dict = {"shared": str(args.shared)}
    if args.synthetic:
        rng = np.random.default_rng(SYNTHETIC_SEED)
        results["self"] = self_check(3 * args.synthetic, rng)
        results["synthetic"] = synthetic_check(args.synthetic, classifier, rng)
        s, h = results["self"], results["synthetic"]
        print_table("no photo needed", ["check", "result"], [
            [f"SVH's own keypoints x{SELF_SCALE}, rotated ({s['postures']} postures): max keypoint error",
             f"median {_mm(s['max_keypoint_error_m']['median'])} mm, max {_mm(s['max_keypoint_error_m']['max'])} mm"],
            ["  max joint error", (f"median {s['max_joint_error_rad']['median']:.3f} rad, "
                                   f"max {s['max_joint_error_rad']['max']:.3f} rad")],
            [f"synthetic hands ({h['hands']}): fingertip residual median / p90",
             f"{_mm(h['median_m'])} / {_mm(h['p90_m'])} mm"],
            ["  same topology posed SVH vs hand", _pct(h["same_topology"])],
            ["  classifier right on the hand / on the posed SVH",
             f"{_pct(h['hand_matches_label'])} / {_pct(h['posed_matches_label'])}"],
        ])
    rows = photo_rows(records, hands, classifier)
    metrics = photo_metrics(rows)
    results.update(photos=metrics, per_photo=rows)
    write_text_atomic(args.out / "results.json", json.dumps(results, indent=1) + "\n")
    print_photos(rows, metrics)
    print(f"\nwrote {args.out / 'results.json'}")
    m = metrics
    print(f"photo_retarget: {m['found']}/{m['photos']} hands found, {m['recognised']} recognised; fingertip residual "
          f"median {_mm(m['median_m'])} mm, p90 {_mm(m['p90_m'])} mm; same topology "
          f"{_pct(m['same_topology_recognised'])} of recognised; "
          f"{1e3 * (m['seconds_per_retarget']['median'] or 0):.0f} ms per retarget")
    return 0


if __name__ == "__main__":
    sys.exit(main())
