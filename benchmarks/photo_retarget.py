"""Retargeting real photos' hands to a receiver (the SVH; ``--receiver``), and the learned handover to it.

    .venv-vision/bin/python benchmarks/photo_retarget.py [--shared ../shared] [--out out/photo_retarget]
        [--keypoints-cache out/real_grasps/keypoints.npz] [--synthetic N] [--handovers N] [--no-shield]
        [--max-deviation RAD] [--no-hold-check] [--synthetic-handovers N] [--choose-prior N] [--no-photos]
        [--receiver NAME]

Photos: every photo of ``real_grasps/labels.json`` (which includes ``real_hands``), with
MediaPipe's keypoints through ``real_grasps.py``'s loader and cache (left hands
mirrored; a hand the classifier's keypoint validation rejects counts as not found).
Each found hand is retargeted twice: as is (``hand.retarget.retarget_to_receiver``, no pull,
"free") and, where the shipped classifier (``GraspClassifier.load_default``) recognises its
topology (not "uncertain"), as that grasp (``trials.photo_handover.pose_receiver``: the
least pull towards the topology's waiting posture with which the classifier reads the
posed receiver as that topology ("read"), then, unless ``--no-hold-check``, the least pull of
``HOLD_CHECK_PULLS`` from there with which the posed receiver also holds the topology's object in
a scripted handover (``holds_in_scripted_handover``); the receiver of ``demo --photo``;
``--max-deviation`` also keeps every joint within RAD of that waiting posture). Scored over
the found hands and over the recognised ones: the fingertip residual (mm; against the hand with each finger
scaled to the SVH's, and against the hand scaled as a whole; also of the free pose fitted
to the fingertips alone, the bound of what the SVH can copy), its median and 90th
percentile over all fingertips, per finger; the posed receiver's topology (argmax) against the
photo's, and how often the free pose reads as another grasp (which, as which); then, for
each recognised photo (``--handovers`` N, the first N; default all, 0 to skip), the learned
handover (the shipped policy, behind the clearance shield unless ``--no-shield``) of the
topology's object to the posed receiver: how many hold (status SUCCESS).

Before the photos, two checks that need no photo (``--synthetic`` N per topology, 0 to
skip): the SVH's own keypoints at random postures, scaled by 1.3 and turned by a random
rotation, retargeted back (keypoint error, joint error); and synthetic human hands of a
seed nothing was chosen on (``SYNTHETIC_SEED``; ``grasp.training.synthesis``, 2 mm
observation noise), scored as the photos (posed as read, without the hold check); with
``--synthetic-handovers`` N, N of them per topology (another draw of that seed, or of
``--synthetic-seed``: ``TUNING_SEED`` reproduces the runs the hold check's criterion was
chosen on) posed as the photos are and all handed over as they are. ``--no-photos``: only
these checks, no ``../shared`` needed. The hold check runs while posing, so for every
recognised photo whatever ``--handovers`` says (``--no-hold-check`` for a quick run); ``--topologies`` keeps
only the photos recognised as those (among the first ``--handovers`` recognised ones), the rest left out.
``--choose-prior`` N: the sweep that chose
the receiver's ``RetargetTuning.template_prior_weight`` (synthetic hands of ``TUNING_SEED``, N per
topology; a fixed pull for every hand: residual and same-topology share per weight).
Writes ``results.json`` into ``--out``; the last printed line is a one-line summary.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from functools import partial
from pathlib import Path

import numpy as np
from real_grasps import SetupError, add_data_arguments, load_hands, print_table
from tqdm import tqdm

from handover_drake.files import write_text_atomic
from handover_drake.grasp import TOPOLOGIES
from handover_drake.grasp.classifier import GraspClassifier
from handover_drake.grasp.training.synthesis import (
    random_rotations,
    sample_persons,
    synthesize_grasps,
)
from handover_drake.grasp.validation import validate_keypoints
from handover_drake.hand.receivers import get_receiver, receiver_name
from handover_drake.hand.retarget import retarget_to_receiver
from handover_drake.trials.photo_handover import holds_in_scripted_handover, pose_receiver

DEFAULT_BENCHMARK_RECEIVER = "schunk_svh"

SYNTHETIC_SEED = 7  # scoring only: nothing was chosen on it
TUNING_SEED = 11  # synthetic hands the retarget's weights were chosen on (--choose-prior)
PRIOR_SWEEP = (0.0, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0, 1.0e4)
SAME_TOPOLOGY_GOAL = 0.9  # the target: the template_prior_weight is the least weight of the sweep reaching it
SELF_SCALE = 1.3
SHIELD_MARGIN = 0.001  # m: the demo's and the evaluation's --shield 1
TIP_NAMES = ("thumb", "index", "middle", "ring", "little")


def _mm(x) -> str:
    return "-" if x is None else f"{1e3 * x:.1f}"


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.0f}%"


def _share(values) -> float | None:
    values = list(values)
    return float(np.mean(values)) if values else None


def _stats(tips) -> dict:
    """Median and p90 (m) over all fingertips of (N, 5) residuals, and per finger medians and p90s."""
    tips = np.asarray(tips, dtype=float).reshape(-1, 5)
    if tips.size == 0:
        return {"median_m": None, "p90_m": None, "per_finger_median_m": None, "per_finger_p90_m": None}
    return {"median_m": float(np.median(tips)), "p90_m": float(np.percentile(tips, 90)),
            "per_finger_median_m": dict(zip(TIP_NAMES, np.median(tips, axis=0).tolist())),
            "per_finger_p90_m": dict(zip(TIP_NAMES, np.percentile(tips, 90, axis=0).tolist()))}


def self_check(n: int, rng: np.random.Generator, receiver: str = DEFAULT_BENCHMARK_RECEIVER) -> dict:
    """The receiver's keypoints at ``n`` random postures, scaled and rotated, retargeted back."""
    hand = get_receiver(receiver)
    kinematics = hand.kinematics()
    q_true = rng.uniform(hand.lower, hand.upper, (n, len(hand.lower)))
    rotations = random_rotations(n, rng)
    keypoint_error, joint_error = [], []
    for q, R in tqdm(zip(q_true, rotations), total=n, desc="receiver self-check", unit="posture", leave=False):
        keypoints = SELF_SCALE * kinematics.keypoints(q) @ R.T + rng.uniform(-0.5, 0.5, 3)
        result = retarget_to_receiver(keypoints, receiver=receiver)
        keypoint_error.append(np.linalg.norm(result.keypoints - kinematics.keypoints(q), axis=1).max())
        joint_error.append(np.abs(result.q - q).max())
    return {"postures": n, "max_keypoint_error_m": {"median": float(np.median(keypoint_error)),
                                                    "max": float(np.max(keypoint_error))},
            "max_joint_error_rad": {"median": float(np.median(joint_error)), "max": float(np.max(joint_error))}}


def synthetic_hands(per_topology: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(keypoints (6 N, 21, 3), labels (6 N,)) of synthetic human hands, 2 mm observation noise."""
    labels = np.repeat(np.arange(len(TOPOLOGIES)), per_topology)
    persons = sample_persons(per_topology, rng)
    samples = synthesize_grasps(labels, np.tile(np.arange(per_topology), len(TOPOLOGIES)), persons, rng,
                                obs_noise_m=0.002)
    return samples.keypoints, labels


def pose_row(keypoints: np.ndarray, classifier: GraspClassifier, max_deviation: float | None = None,
             hold_check: bool = False, receiver: str = DEFAULT_BENCHMARK_RECEIVER) -> dict:
    """One hand: its topology, the free and the posed (as its recognised grasp; with ``hold_check``
    also holding its object) receiver, and their scores."""
    codes, probabilities, uncertain = classifier.classify(keypoints[None])
    code = None if uncertain[0] else str(codes[0])
    start = time.perf_counter()
    free = retarget_to_receiver(keypoints, receiver=receiver)
    free_seconds = time.perf_counter() - start
    fit = None
    if code is not None:
        holds = partial(holds_in_scripted_handover, topology=code, receiver=receiver) if hold_check else None
        fit = pose_receiver(keypoints, code, classifier.classify, max_deviation, holds, receiver)
    posed = free if fit is None else fit.posed
    read = free if fit is None else fit.read
    seconds = time.perf_counter() - start
    tips_only = retarget_to_receiver(keypoints, fingertips_only=True, receiver=receiver)
    _, p, unc = classifier.classify(np.array([free.keypoints, posed.keypoints]))
    photo_topology = TOPOLOGIES[int(probabilities[0].argmax())]
    row = {"photo_topology": photo_topology, "photo_uncertain": bool(uncertain[0]),
           "photo_p": float(probabilities[0].max()),
           "free_topology": TOPOLOGIES[int(p[0].argmax())], "free_uncertain": bool(unc[0]),
           "posed_topology": TOPOLOGIES[int(p[1].argmax())], "posed_uncertain": bool(unc[1]),
           "posed_p": float(p[1].max()), "prior_weight": float(posed.prior_weight),
           "prior_weight_read": float(read.prior_weight),
           "hold_checks": 0 if fit is None else fit.hold_checks,
           "receiver_holds": None if fit is None else fit.holds,
           "read_fingertip_residual_m": read.fingertip_residual_m.tolist(),
           "read_accepted": read.accepted, "scale": posed.scale, "q": posed.q.tolist(), "q_free": free.q.tolist(),
           "fingertip_residual_m": posed.fingertip_residual_m.tolist(),
           "fingertip_residual_uniform_m": posed.fingertip_residual_uniform_m.tolist(),
           "free_fingertip_residual_m": free.fingertip_residual_m.tolist(),
           "tips_only_fingertip_residual_m": tips_only.fingertip_residual_m.tolist(),
           "free_fingertip_residual_uniform_m": free.fingertip_residual_uniform_m.tolist(),
           "residual_per_keypoint_m": posed.residual_per_keypoint_m.tolist(),
           "seconds_free": free_seconds, "seconds": seconds}
    row["free_same_topology"] = row["free_topology"] == photo_topology
    row["same_topology"] = row["posed_topology"] == photo_topology
    return row


def pose_metrics(rows: list[dict]) -> dict:
    """Totals over found hands (``rows`` with ``found``) and over the recognised ones."""
    found = [r for r in rows if r.get("found", True)]
    recognised = [r for r in found if not r["photo_uncertain"]]

    def over(rs: list[dict]) -> dict:
        return {"hands": len(rs), "posed": _stats([r["fingertip_residual_m"] for r in rs]),
                "read": _stats([r["read_fingertip_residual_m"] for r in rs]),
                "posed_uniform": _stats([r["fingertip_residual_uniform_m"] for r in rs]),
                "free": _stats([r["free_fingertip_residual_m"] for r in rs]),
                "tips_only": _stats([r["tips_only_fingertip_residual_m"] for r in rs]),
                "free_uniform": _stats([r["free_fingertip_residual_uniform_m"] for r in rs]),
                "same_topology": _share(r["same_topology"] for r in rs),
                "free_same_topology": _share(r["free_same_topology"] for r in rs),
                "seconds_per_retarget": {"free_median": float(np.median([r["seconds_free"] for r in rs])),
                                         "posed_median": float(np.median([r["seconds"] for r in rs])),
                                         "posed_max": float(np.max([r["seconds"] for r in rs]))} if rs else None}

    return {"found": over(found), "recognised": {
        **over(recognised),
        "reads_as_recognised": _share(bool(r["read_accepted"]) for r in recognised),
        "prior_weights": dict(sorted(Counter(f"{r['prior_weight']:g}" for r in recognised).items(),
                                     key=lambda kv: float(kv[0]))),
        "pulled_further_to_hold": sum(r["prior_weight"] > r["prior_weight_read"] for r in recognised),
        "no_posture_holds": sum(r["receiver_holds"] is False for r in recognised),
        "hold_checks": sum(r["hold_checks"] for r in recognised),
        "free_misreads": dict(Counter(f"{r['photo_topology']}->{r['free_topology']}" for r in recognised
                                      if not r["free_same_topology"]).most_common())}}


def synthetic_check(per_topology: int, classifier: GraspClassifier, rng: np.random.Generator,
                    max_deviation: float | None = None, receiver: str = DEFAULT_BENCHMARK_RECEIVER) -> dict:
    """Synthetic human hands scored as the photos, and the classifier on the hand against the label."""
    keypoints, labels = synthetic_hands(per_topology, rng)
    rows = [pose_row(k, classifier, max_deviation, receiver=receiver)
            for k in tqdm(keypoints, desc="posing synthetic hands", unit="hand", leave=False)]
    hand = np.array([TOPOLOGIES.index(r["photo_topology"]) for r in rows])
    posed = np.array([TOPOLOGIES.index(r["posed_topology"]) for r in rows])
    return {**pose_metrics(rows), "hand_matches_label": float(np.mean(hand == labels)),
            "posed_matches_label": float(np.mean(posed == labels))}


def choose_prior(per_topology: int, classifier: GraspClassifier, receiver: str = DEFAULT_BENCHMARK_RECEIVER) -> dict:
    """A fixed pull towards the recognised topology's waiting posture, per weight of ``PRIOR_SWEEP``,
    on synthetic hands of ``TUNING_SEED``: fingertip residual and same-topology share over the
    recognised hands; the least weight reaching ``SAME_TOPOLOGY_GOAL``."""
    keypoints, _ = synthetic_hands(per_topology, np.random.default_rng(TUNING_SEED))
    codes, probabilities, uncertain = classifier.classify(keypoints)
    recognised = [i for i in range(len(keypoints)) if not uncertain[i]]
    sweep = []
    for weight in tqdm(PRIOR_SWEEP, desc="--choose-prior weights", unit="weight", leave=False):
        results = [retarget_to_receiver(keypoints[i], str(codes[i]), weight, receiver=receiver) for i in recognised]
        posed = classifier.predict_proba(np.array([r.keypoints for r in results])).argmax(axis=1)
        sweep.append({"weight": weight, **_stats([r.fingertip_residual_m for r in results]),
                      "same_topology": float(np.mean(posed == probabilities[recognised].argmax(axis=1)))})
    reaching = [s["weight"] for s in sweep if s["same_topology"] >= SAME_TOPOLOGY_GOAL]
    chosen = min(reaching) if reaching else None
    print_table(f"--choose-prior: a fixed pull, synthetic hands of seed {TUNING_SEED} ({len(recognised)} recognised)",
                ["weight", "residual median", "p90", *TIP_NAMES, "same topology"],
                [[f"{s['weight']:g}", _mm(s["median_m"]), _mm(s["p90_m"]),
                  *[_mm(v) for v in s["per_finger_median_m"].values()], _pct(s["same_topology"])] for s in sweep])
    print(f"least weight with same topology >= {_pct(SAME_TOPOLOGY_GOAL)}: {chosen} "
          f"(the receiver's template_prior_weight = {get_receiver(receiver).retarget_tuning.template_prior_weight:g})")
    return {"seed": TUNING_SEED, "hands": len(keypoints), "recognised": len(recognised), "sweep": sweep,
            "least_weight_reaching_goal": chosen}


def synthetic_handover_rows(per_topology: int, classifier: GraspClassifier, rng: np.random.Generator,
                            max_deviation: float | None, hold_check: bool,
                            receiver: str = DEFAULT_BENCHMARK_RECEIVER) -> list[dict]:
    """``pose_row`` for synthetic human hands posed as the photos are (for ``run_handovers``)."""
    keypoints, labels = synthetic_hands(per_topology, rng)
    return [{"image": f"synthetic_{i}_{TOPOLOGIES[label]}", "label": TOPOLOGIES[label], "found": True,
             **pose_row(k, classifier, max_deviation, hold_check, receiver)}
            for i, (k, label) in enumerate(tqdm(zip(keypoints, labels), total=len(labels),
                                                desc="posing synthetic hands", unit="hand", leave=False))]


def photo_rows(records, hands, classifier: GraspClassifier, max_deviation: float | None = None,
               hold_check: bool = False, receiver: str = DEFAULT_BENCHMARK_RECEIVER) -> list[dict]:
    """One row per photo: found or not, and ``pose_row``'s scores."""
    rows = []
    for record in tqdm(records, desc="posing photos", unit="photo", leave=False):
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
        row.update(found=True, handedness=hand.handedness,
                   **pose_row(keypoints, classifier, max_deviation, hold_check, receiver))
    return rows


def run_handovers(rows: list[dict], limit: int | None, shield: bool,
                  receiver: str = DEFAULT_BENCHMARK_RECEIVER) -> dict:
    """The learned handover to the posed receiver of each recognised photo (the first ``limit``)."""
    from handover_drake.control.clearance_shield import ClearanceShield
    from handover_drake.rl.run_folder import load_shipped_policy
    from handover_drake.trials.photo_handover import hand_over_to_posed_hand

    policy = load_shipped_policy()
    guard = ClearanceShield(margin=SHIELD_MARGIN) if shield else None
    chosen = [r for r in rows if r["found"] and not r["photo_uncertain"]][:limit]
    started = time.perf_counter()
    for i, row in enumerate(chosen):
        start = time.perf_counter()
        outcome, _, _ = hand_over_to_posed_hand(np.array(row["q"]), row["photo_topology"], policy, guard,
                                                receiver=receiver)
        row["handover"] = outcome.replace(wall_time=time.perf_counter() - start).as_record()
        print(f"  handover {i + 1}/{len(chosen)} {Path(row['image']).name} ({row['photo_topology']}): "
              f"{outcome.status} in {row['handover']['wall_time']:.1f} s", flush=True)
    statuses = Counter(str(r["handover"]["status"]) for r in chosen)
    return {"trials": len(chosen), "held": statuses.get("SUCCESS", 0),
            "hold_rate": statuses.get("SUCCESS", 0) / len(chosen) if chosen else None,
            "statuses": dict(statuses), "shield": shield, "wall_time_s": time.perf_counter() - started}


def print_poses(title: str, m: dict) -> None:
    """The residual and topology totals of ``pose_metrics``."""
    rows = []
    for group in ("found", "recognised"):
        g = m[group]
        if not g["hands"]:
            continue
        for key, name in (("tips_only", "free, fingertips only (the receiver's bound)"), ("free", "free"),
                          ("read", "read as the grasp"), ("posed", "posed"),
                          ("free_uniform", "free, uniform scale"),
                          ("posed_uniform", "posed, uniform scale")):
            s = g[key]
            rows.append([f"{group} ({g['hands']}): {name}", _mm(s["median_m"]), _mm(s["p90_m"]),
                         *[f"{_mm(s['per_finger_median_m'][f])}/{_mm(s['per_finger_p90_m'][f])}" for f in TIP_NAMES]])
    print_table(f"{title}: fingertip residual, mm (median / p90; per finger median/p90)",
                ["hands: pose", "median", "p90", *TIP_NAMES], rows)
    r = m["recognised"]
    print_table(f"{title}: the posed receiver's topology against the hand's", ["measure", "value"], [
        ["same topology, recognised: free / posed",
         f"{_pct(r['free_same_topology'])} / {_pct(r['same_topology'])} of {r['hands']}"],
        ["same topology, all found: free / posed",
         f"{_pct(m['found']['free_same_topology'])} / {_pct(m['found']['same_topology'])} of {m['found']['hands']}"],
        ["read as the recognised grasp (not uncertain) on the pull ladder", _pct(r["reads_as_recognised"])],
        ["pull used (weight: hands)", " ".join(f"{w}: {n}" for w, n in r["prior_weights"].items())],
        *([["pulled further to hold / no posture held / scripted hold checks",
            f"{r['pulled_further_to_hold']} / {r['no_posture_holds']} / {r['hold_checks']}"]]
          if r["hold_checks"] else []),
        ["free pose read as another grasp (hand -> receiver: n)",
         " ".join(f"{k}: {n}" for k, n in r["free_misreads"].items()) or "-"],
        ["seconds per pose (hold checks included), free median / posed median / max",
         "-" if r["seconds_per_retarget"] is None else
         "{free_median:.3f} / {posed_median:.3f} / {posed_max:.3f}".format(**r["seconds_per_retarget"])],
    ])


def print_handovers(title: str, ho: dict) -> None:
    """``run_handovers``'s totals."""
    print_table(title, ["measure", "value"], [
        ["held (SUCCESS) / trials", f"{ho['held']} / {ho['trials']} ({_pct(ho['hold_rate'])})"],
        ["statuses", " ".join(f"{k}: {n}" for k, n in ho["statuses"].items())],
        ["wall time (s)", f"{ho['wall_time_s']:.0f}"]])


def photos_of_topologies(records, hands, classifier: GraspClassifier, topologies, limit: int | None) -> list:
    """The records of ``records`` whose hand is found and recognised (not uncertain) as one of ``topologies``,
    among the first ``limit`` recognised ones (None: all)."""
    chosen, recognised = [], 0
    for record in records:
        hand = hands[record.image]
        if limit is not None and recognised >= limit:
            break
        if not hand.found:
            continue
        try:
            keypoints = validate_keypoints(hand.right_hand())
        except ValueError:
            continue
        codes, _, uncertain = classifier.classify(keypoints[None])
        if uncertain[0]:
            continue
        recognised += 1
        if str(codes[0]) in topologies:
            chosen.append(record)
    return chosen


def photo_report(args, records, hands, classifier: GraspClassifier, hold_check: bool) -> dict:
    """The photos' rows, their totals and (``--handovers``) their handovers, printed."""
    if args.topologies:
        records = photos_of_topologies(records, hands, classifier, args.topologies,
                                       None if args.handovers < 0 else args.handovers)
    rows = photo_rows(records, hands, classifier, args.max_deviation, hold_check, args.receiver)
    metrics = {"photos": len(rows), **pose_metrics(rows), "handovers": None}
    print_table("photos (found hands; residuals in mm against the per-finger scaled hand; '?' = uncertain)",
                ["image", "label", "photo", "free receiver", "posed receiver", "pull", "scale", *TIP_NAMES, "pose ms"],
                [[Path(r["image"]).name, r["label"], r["photo_topology"] + "?" * r["photo_uncertain"],
                  r["free_topology"] + "?" * r["free_uncertain"], r["posed_topology"] + "?" * r["posed_uncertain"],
                  f"{r['prior_weight']:g}", f"{r['scale']:.2f}", *[_mm(x) for x in r["fingertip_residual_m"]],
                  f"{1e3 * r['seconds']:.0f}"] for r in rows if r["found"]])
    print_poses(f"photos ({metrics['photos']}, {metrics['found']['hands']} hands found)", metrics)
    if args.handovers:
        print(f"\nlearned handovers to the posed receiver{'' if args.no_shield else ', behind the clearance shield'}:")
        metrics["handovers"] = run_handovers(rows, None if args.handovers < 0 else args.handovers,
                                             not args.no_shield, args.receiver)
        print_handovers("handovers to the posed receiver, recognised photos", metrics["handovers"])
    return {"photos": metrics, "per_photo": rows}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_data_arguments(parser, tiny=False)
    parser.set_defaults(out=Path("out/photo_retarget"), keypoints_cache=Path("out/real_grasps/keypoints.npz"))
    parser.add_argument("--synthetic", type=int, default=10,
                        help="synthetic hands per topology and receiver self-checks / 3 (0: photos only; default 10)")
    parser.add_argument("--handovers", type=int, default=-1,
                        help="learned handovers to the posed receiver of the first N recognised photos "
                             "(default -1: all; "
                             "0: none)")
    parser.add_argument("--max-deviation", type=float, default=None, metavar="RAD",
                        help="keep the posed receiver's joints within RAD of the recognised topology's waiting posture "
                             "(default: no bound; 0.13 is two standard deviations of the per-joint shift of the "
                             "env's receiver postures, hand.receivers.GraspHabit)")
    parser.add_argument("--no-shield", action="store_true", help="the handovers without the clearance shield")
    parser.add_argument("--no-hold-check", action="store_true",
                        help="pose the receiver only as far as the classifier needs (no scripted hold check)")
    parser.add_argument("--no-photos", action="store_true",
                        help="only the checks that need no photo (no ../shared needed)")
    parser.add_argument("--synthetic-handovers", type=int, default=0, metavar="N",
                        help="also N synthetic hands per topology posed as the photos and handed over, all of them "
                             "(default 0)")
    parser.add_argument("--synthetic-seed", type=int, default=SYNTHETIC_SEED,
                        help=f"the synthetic hands' seed (default {SYNTHETIC_SEED}, scored only; the hold check's "
                             f"criterion was chosen on {TUNING_SEED})")
    parser.add_argument("--choose-prior", type=int, default=0, metavar="N",
                        help="also the sweep that chose the fixed prior weight, N synthetic hands per topology")
    parser.add_argument("--receiver", type=receiver_name, default=DEFAULT_BENCHMARK_RECEIVER,
                        help=f"the receiver hand posed (default {DEFAULT_BENCHMARK_RECEIVER}; human: the human hand)")
    parser.add_argument("--topologies", nargs="+", choices=TOPOLOGIES, metavar="CODE",
                        help="only the photos recognised as these topologies (among the first --handovers recognised "
                             "ones): posed and handed over as in the full run, the others left out (default all)")
    parser.add_argument("--tiny", action="store_true",
                        help="a smoke run of seconds (--no-photos, 1 synthetic hand per topology, no handover; into <out>/tiny): "
                             "checks that it runs, its figures mean nothing")
    args = parser.parse_args(argv)
    if args.tiny:
        args.no_photos, args.synthetic, args.handovers, args.out = True, 1, 0, args.out / "tiny"
    if args.synthetic < 0 or args.choose_prior < 0 or args.synthetic_handovers < 0:
        parser.error("--synthetic, --synthetic-handovers and --choose-prior must be >= 0")
    records, hands = [], {}
    try:
        if not args.no_photos:
            records, hands = load_hands(args)
    except (SetupError, FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    started = time.perf_counter()
    classifier = GraspClassifier.load_default()
    hold_check = not args.no_hold_check
    results: dict = {"shared": None if args.no_photos else str(args.shared), "max_deviation": args.max_deviation,
                     "hold_check": hold_check, "synthetic_seed": args.synthetic_seed, "receiver": args.receiver}
    if args.choose_prior:
        results["choose_prior"] = choose_prior(args.choose_prior, classifier, args.receiver)
    if args.synthetic:
        rng = np.random.default_rng(SYNTHETIC_SEED)
        results["self"] = s = self_check(3 * args.synthetic, rng, args.receiver)
        results["synthetic"] = h = synthetic_check(args.synthetic, classifier, rng, args.max_deviation, args.receiver)
        print_table("no photo needed", ["check", "result"], [
            [f"the receiver's own keypoints x{SELF_SCALE}, rotated ({s['postures']} postures): max keypoint error",
             f"median {_mm(s['max_keypoint_error_m']['median'])} mm, max {_mm(s['max_keypoint_error_m']['max'])} mm"],
            ["  max joint error", (f"median {s['max_joint_error_rad']['median']:.3f} rad, "
                                   f"max {s['max_joint_error_rad']['max']:.3f} rad")],
            [f"synthetic hands (seed {SYNTHETIC_SEED}): classifier right on the hand / on the posed receiver",
             f"{_pct(h['hand_matches_label'])} / {_pct(h['posed_matches_label'])}"]])
        print_poses(f"synthetic hands (seed {SYNTHETIC_SEED})", h)
    if args.synthetic_handovers:
        synthetic = synthetic_handover_rows(args.synthetic_handovers, classifier,
                                            np.random.default_rng(args.synthetic_seed), args.max_deviation, hold_check,
                                            args.receiver)
        print(f"\nlearned handovers to synthetic hands (seed {args.synthetic_seed}) posed as the photos:")
        results["synthetic_handovers"] = {**pose_metrics(synthetic),
                                          "handovers": run_handovers(synthetic, None, not args.no_shield,
                                                                     args.receiver)}
        print_poses(f"synthetic hands handed over (seed {args.synthetic_seed})", results["synthetic_handovers"])
        print_handovers("handovers to the posed receiver, synthetic hands", results["synthetic_handovers"]["handovers"])
        results["synthetic_handovers"]["per_hand"] = synthetic
    if not args.no_photos:
        results.update(photo_report(args, records, hands, classifier, hold_check))
    results["wall_time_s"] = time.perf_counter() - started
    write_text_atomic(args.out / "results.json", json.dumps(results, indent=1) + "\n")
    print(f"\nwrote {args.out / 'results.json'}")
    summary = []
    if "photos" in results:
        found, rec, ho = (results["photos"][key] for key in ("found", "recognised", "handovers"))
        summary.append(
            f"{found['hands']}/{results['photos']['photos']} hands found, {rec['hands']} recognised; fingertip "
            f"residual (per-finger scaled) median {_mm(rec['posed']['median_m'])} mm, "
            f"p90 {_mm(rec['posed']['p90_m'])} mm "
            f"(recognised, posed); same topology {_pct(rec['same_topology'])} of recognised "
            f"({_pct(rec['free_same_topology'])} without the pull); "
            + (f"{ho['held']}/{ho['trials']} handovers held" if ho else "handovers not run"))
    if "synthetic_handovers" in results:
        sh = results["synthetic_handovers"]
        summary.append(f"synthetic hands: {sh['handovers']['held']}/{sh['handovers']['trials']} handovers held, "
                       f"residual median {_mm(sh['recognised']['posed']['median_m'])} mm")
    if "synthetic" in results:
        sy = results["synthetic"]["recognised"]
        summary.insert(0, f"synthetic hands: fingertip residual median {_mm(sy['free']['median_m'])} mm free, "
                          f"{_mm(sy['posed']['median_m'])} mm posed")
    only = f"only the photos recognised as {' '.join(args.topologies)}; " if args.topologies else ""
    print(f"photo_retarget ({args.receiver}): {only}{'; '.join(summary) or 'no photos'}; "
          f"{'' if hold_check else 'no hold check; '}"
          f"{results['wall_time_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
