"""Grasp recognition on real photos: ``../shared/real_grasps`` (62 labelled, 22 of them ``../shared/real_hands``).

    .venv-vision/bin/python benchmarks/real_grasps.py [--shared ../shared] [--out out/real_grasps]
        [--keypoints-cache FILE] [--model PATH | --loso] [--before OLD.pt] [--threshold P]
        [--no-plausibility] [--no-angles] [--moved-generator]

Each photo of ``real_grasps/labels.json`` goes through the recogniser's own path
(``grasp.recognition.recognize_image``: MediaPipe, 60° field of view), left hands are
mirrored, and a predict_fn gives the six calibrated topology probabilities and the
"uncertain" answer: by default the shipped classifier (or ``--model``), which must never
have seen these photos (refused otherwise, except for its grasp gate: a gate fitted on the
photos, ``grasp.training.gate_training``, is refitted leave-one-source-out, each source's
hands gated by the gate fitted on the other sources); with ``--loso``, leave-one-source-out
(``grasp.training.real_training.leave_one_source_out``): each source's hands scored by
the synthetic model tuned and calibrated on the other sources only. ``--before`` also
scores an older model as is and prints the before/after table of the targets.
``--adapt-by-source``: each source as one "person": every grasp hand of a source with
at least two is scored by the shipped model adapted (``GraspClassifier.adapt``) on the
source's other grasp hands (leave one out within the source), against no adaptation. The keypoints are cached (``--keypoints-cache``, default
``<out>/keypoints.npz``, keyed by photo) and only photos the cache lacks are detected, so
MediaPipe (the ``[vision]`` extra) is needed only then; scoring another classifier
reuses them.

Scored: hands found (overall, per label); top-1 accuracy on found hands with a grasp
label (label != none), strict and with the labellers' second choice (``alt``) counting
half, over all labels and over the sure ones (confidence medium/high), and on the sure
ones the classifier answered (not uncertain); how many grasp and ``none`` hands it
called uncertain (and how many of the ``none`` hands labelled with confidence medium/high); per-source accuracy; the confusion matrix (rows true label incl.
none, columns predicted, "uncertain" and "no hand"); calibration (10-bin reliability
diagram of top-1 probability vs accuracy, expected calibration error); the abstention trade-off (abstain when the top probability
is below t, t = 0.30..0.99: share of found grasp hands answered, accuracy on those, share
of found ``none`` hands abstained); the mean top probability on wrong answers and on
``none`` hands. Writes ``results.json`` (atomically) and three PNGs into ``--out``;
the last printed line is a one-line summary.

By default the skeleton plausibility test (``grasp.plausibility``) is refitted for each
source on the other sources (``plausibility_training.leave_one_source_out_reasons``) and the
hands it declines count as uncertain (the run without it is printed beside); and the
angle-feature regression (``grasp.training.angle_regression``, fitted on synthetic grasps
and the other sources' grasp hands, its gate likewise) is scored beside the paper's MLP.
Per model, the risk-coverage curve of the sure grasp hands (``risk_coverage.png``, and in
``results.json``) with its operating point chosen leave-one-source-out and the ECE of the
hands it answers; and, apart from the hand alone, its reading weighed by the object each photo
shows (``note_object`` of the label's note, ``grasp.affordances``).

The photos stay in ``../shared`` (their licences): nothing here copies them. A model
fitted on them is only scored leave-one-source-out (``../shared/real_grasps/README.md``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from handover_drake.files import write_atomic_with, write_text_atomic
from handover_drake.grasp import TOPOLOGIES
from handover_drake.grasp.real_photos import (
    LABELS,
    SURE,
    GraspPhoto,
    Hand,
    SetupError,
    detect_keypoints,
    load_labels,
)
from handover_drake.perception.backends import DEFAULT_PHOTO_BACKEND, PHOTO_BACKENDS

REPO = Path(__file__).resolve().parents[1]
DEFAULT_SHARED = REPO.parent / "shared"
TINY_PHOTOS = 12  # photos of a --tiny run
THRESHOLDS = np.round(np.arange(0.30, 0.995, 0.01), 2)
PRINTED_THRESHOLDS = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99)
NUM_BINS = 10
OPERATING_ACCURACY = 0.85
PredictFn = Callable[[np.ndarray], tuple]  # right-hand keypoints (N, 21, 3) -> (probabilities (N, 6), uncertain (N,))


def classifier_predict_fn(classifier) -> PredictFn:
    """The calibrated probabilities and uncertain answers of ``classifier`` (a ``GraspClassifier``)."""
    return lambda keypoints: classifier.classify(keypoints)[1:]


def answers_predict_fn(answers: dict[str, tuple[np.ndarray, bool]], real) -> PredictFn:
    """A predict_fn that looks up precomputed answers ({image: (probabilities, uncertain)}) of ``real``'s hands."""
    index = {k.tobytes(): image for k, image in zip(np.asarray(real.keypoints, dtype=float), real.images)}

    def predict(keypoints):
        rows = [answers[index[np.asarray(k, dtype=float).tobytes()]] for k in keypoints]
        return np.array([p for p, _ in rows]), np.array([u for _, u in rows])

    return predict


def _credit(predicted: str, record: GraspPhoto) -> float:
    return 1.0 if predicted == record.label else 0.5 if predicted == record.alt else 0.0


def _accuracy(rows: list[dict]) -> dict:
    return {"n": len(rows), "strict": _mean([r["correct"] for r in rows]),
            "alt_half": _mean([r["credit"] for r in rows])}


def _mean(values) -> float | None:
    return float(np.mean(values)) if len(values) else None


def score(records: list[GraspPhoto], hands: dict[str, Hand], predict_fn: PredictFn,
          threshold: float | None = None) -> dict:
    """All metrics (see the module docstring) of ``predict_fn`` on the hands found in ``records``' photos.

    A hand the classifier's keypoint validation rejects counts as not found (listed in ``rejected``).
    ``predict_fn`` gives (probabilities, uncertain); ``threshold``: also score abstaining below it (``at_threshold``).
    """
    from handover_drake.grasp.validation import validate_keypoints

    rows, rejected, keypoints = [], [], []
    for record in records:
        hand = hands[record.image]
        row = {"image": record.image, "source": record.source, "label": record.label, "alt": record.alt,
               "confidence": record.confidence, "found": hand.found, "handedness": hand.handedness,
               "attempt": hand.attempt, "predicted": None, "top_p": None, "probabilities": None,
               "uncertain": None, "correct": None, "credit": None}
        if hand.found:
            try:
                keypoints.append(validate_keypoints(hand.right_hand()))
            except ValueError as exc:
                rejected.append({"image": record.image, "error": str(exc)})
                row["found"] = False
        rows.append(row)
    scored = [(row, record) for row, record in zip(rows, records) if row["found"]]
    probabilities, uncertain = (predict_fn(np.array(keypoints)) if keypoints
                                else (np.zeros((0, len(TOPOLOGIES))), np.zeros(0, bool)))
    probabilities = np.asarray(probabilities, dtype=float).reshape(-1, len(TOPOLOGIES))
    for (row, record), p, u in zip(scored, probabilities, np.asarray(uncertain, dtype=bool)):
        predicted = TOPOLOGIES[int(p.argmax())]
        row.update(predicted=predicted, top_p=float(p.max()), uncertain=bool(u),
                   probabilities=dict(zip(TOPOLOGIES, np.round(p, 4).tolist())),
                   correct=float(predicted == record.label), credit=_credit(predicted, record))
    found = [row for row in rows if row["found"]]
    grasp = [row for row in found if row["label"] != "none"]
    none = [row for row in found if row["label"] == "none"]
    return {
        "photos": len(rows), "found": len(found), "rejected": rejected,
        "per_label": {label: _label_counts([r for r in rows if r["label"] == label], label) for label in LABELS},
        "accuracy": {"all": _accuracy(grasp), "sure": _accuracy([r for r in grasp if r["confidence"] in SURE]),
                     "sure_answered": _accuracy([r for r in grasp if r["confidence"] in SURE and not r["uncertain"]])},
        "uncertain": {"grasp": _mean([r["uncertain"] for r in grasp]), "none": _mean([r["uncertain"] for r in none]),
                      "none_sure": _mean([r["uncertain"] for r in none if r["confidence"] in SURE])},
        "per_source": {source: {"photos": sum(r["source"] == source for r in rows),
                                "found": sum(r["source"] == source for r in found),
                                **_accuracy([r for r in grasp if r["source"] == source])}
                       for source in sorted({r.source for r in records})},
        "confusion": confusion(rows),
        "calibration": calibration(grasp),
        "abstention": [abstention(grasp, none, t) for t in THRESHOLDS],
        "mean_top_p": {"correct": _mean([r["top_p"] for r in grasp if r["correct"]]),
                       "wrong": _mean([r["top_p"] for r in grasp if not r["correct"]]),
                       "none": _mean([r["top_p"] for r in none])},
        "threshold": threshold,
        "at_threshold": None if threshold is None else abstention(grasp, none, threshold),
        "per_photo": rows,
    }


def _label_counts(rows: list[dict], label: str) -> dict:
    found = [r for r in rows if r["found"]]
    return {"photos": len(rows), "found": len(found), **(_accuracy(found) if label != "none" else {}),
            "mean_top_p": _mean([r["top_p"] for r in found])}


def confusion(rows: list[dict]) -> dict:
    """Counts: rows the true labels (``LABELS``), columns the predictions, "uncertain" and "no hand"."""
    columns = [*TOPOLOGIES, "uncertain", "no hand"]
    matrix = np.zeros((len(LABELS), len(columns)), dtype=int)
    for r in rows:
        column = "no hand" if not r["found"] else "uncertain" if r["uncertain"] else r["predicted"]
        matrix[LABELS.index(r["label"]), columns.index(column)] += 1
    return {"rows": list(LABELS), "columns": columns, "matrix": matrix.tolist()}


def calibration(rows: list[dict], num_bins: int = NUM_BINS) -> dict:
    """Reliability bins of top-1 probability vs strict accuracy, and the expected calibration error."""
    p = np.array([r["top_p"] for r in rows])
    correct = np.array([r["correct"] for r in rows])
    index = np.minimum((p * num_bins).astype(int), num_bins - 1)
    bins, ece = [], 0.0
    for b in range(num_bins):
        inside = index == b
        n = int(inside.sum())
        bins.append({"lo": b / num_bins, "hi": (b + 1) / num_bins, "n": n,
                     "confidence": float(p[inside].mean()) if n else None,
                     "accuracy": float(correct[inside].mean()) if n else None})
        if n:
            ece += n / len(p) * abs(p[inside].mean() - correct[inside].mean())
    return {"bins": bins, "ece": float(ece) if len(p) else None}


def abstention(grasp: list[dict], none: list[dict], threshold: float) -> dict:
    """Abstaining below ``threshold``: found grasp hands answered, accuracy on them, found none hands abstained."""
    answered = [r for r in grasp if r["top_p"] >= threshold]
    return {"threshold": float(threshold), "grasp_answered": _mean([r["top_p"] >= threshold for r in grasp]),
            "accuracy_answered": _mean([r["correct"] for r in answered]),
            "none_abstained": _mean([r["top_p"] < threshold for r in none])}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    write_atomic_with(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    _pyplot().close(fig)
    return path


def plot_confusion(metrics: dict, path: Path, title: str) -> Path:
    """The confusion matrix as a PNG: counts, shaded by the share of the row."""
    plt = _pyplot()
    conf = metrics["confusion"]
    matrix = np.array(conf["matrix"])
    share = matrix / np.maximum(matrix.sum(axis=1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(5.6, 4.4))
    ax.imshow(share, cmap="Blues", vmin=0, vmax=1)
    for i, j in np.ndindex(matrix.shape):
        if matrix[i, j]:
            ax.text(j, i, str(matrix[i, j]), ha="center", va="center",
                    color="white" if share[i, j] > 0.5 else "black", fontsize=9)
    ax.set_xticks(range(len(conf["columns"])), conf["columns"], rotation=30)
    ax.set_yticks(range(len(conf["rows"])), [f"{label} ({n})" for label, n in zip(conf["rows"], matrix.sum(1))])
    ax.set_xlabel("predicted")
    ax.set_ylabel("true label (photos)")
    ax.set_title(title, fontsize=9)
    return _save(fig, path)


def plot_reliability(metrics: dict, path: Path, title: str) -> Path:
    """The reliability diagram as a PNG: accuracy per top-1 probability bin against the diagonal."""
    plt = _pyplot()
    cal = metrics["calibration"]
    fig, ax = plt.subplots(figsize=(4.4, 4.2))
    ax.plot([0, 1], [0, 1], "k--", lw=1, label="calibrated")
    for b in cal["bins"]:
        if b["n"]:
            ax.bar(b["lo"], b["accuracy"], width=b["hi"] - b["lo"], align="edge", color="tab:blue",
                   edgecolor="white", alpha=0.8)
            ax.plot(b["confidence"], b["accuracy"], "o", color="tab:red", ms=4)
            ax.text(0.5 * (b["lo"] + b["hi"]), b["accuracy"] + 0.02, str(b["n"]), ha="center", fontsize=8)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("top-1 probability")
    ax.set_ylabel("accuracy (found grasp hands)")
    ax.set_title(f"{title}\nECE {_num(cal['ece'])}; n per bin above the bars", fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    return _save(fig, path)


def plot_abstention(metrics: dict, path: Path, title: str) -> Path:
    """The abstention trade-off as a PNG, against the threshold."""
    plt = _pyplot()
    rows = metrics["abstention"]
    t = [r["threshold"] for r in rows]
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    for key, label in (("grasp_answered", "grasp hands answered"), ("accuracy_answered", "accuracy on answered"),
                       ("none_abstained", "none hands abstained")):
        ax.plot(t, [np.nan if r[key] is None else r[key] for r in rows], label=label)
    ax.set_xlabel("threshold on the top probability (abstain below)")
    ax.set_ylabel("share of found hands")
    ax.set_ylim(0, 1.02)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    return _save(fig, path)


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.0f}%"


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"


def print_table(title: str, headers: list[str], rows: list[list]) -> None:
    """A plain-text table: the first column left-aligned, the others right-aligned."""
    cells = [headers] + [[str(c) for c in row] for row in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(headers))]
    print(f"\n{title}")
    for k, row in enumerate(cells):
        print("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))))
        if k == 0:
            print("  ".join("-" * w for w in widths))


def print_report(metrics: dict) -> None:
    """The tables of ``metrics``."""
    print_table("per label (accuracy on found hands)", ["label", "photos", "found", "strict", "alt half", "mean top p"],
                [[label, m["photos"], m["found"], _pct(m.get("strict")), _pct(m.get("alt_half")), _num(m["mean_top_p"])]
                 for label, m in metrics["per_label"].items()])
    acc = metrics["accuracy"]
    print_table("accuracy on found hands with a grasp label", ["labels", "hands", "strict", "alt half"],
                [["all", acc["all"]["n"], _pct(acc["all"]["strict"]), _pct(acc["all"]["alt_half"])],
                 ["sure (medium/high)", acc["sure"]["n"], _pct(acc["sure"]["strict"]), _pct(acc["sure"]["alt_half"])]])
    print_table("per source", ["source", "photos", "found", "grasp hands", "strict", "alt half"],
                [[s, m["photos"], m["found"], m["n"], _pct(m["strict"]), _pct(m["alt_half"])]
                 for s, m in sorted(metrics["per_source"].items(), key=lambda kv: -kv[1]["photos"])])
    conf = metrics["confusion"]
    print_table("confusion (rows true, columns predicted)", ["true \\ pred", *conf["columns"]],
                [[label, *counts] for label, counts in zip(conf["rows"], conf["matrix"])])
    cal = metrics["calibration"]
    print_table(f"reliability (found grasp hands; ECE {_num(cal['ece'])})", ["top-1 p", "hands", "mean p", "accuracy"],
                [[f"{b['lo']:.1f}-{b['hi']:.1f}", b["n"], _num(b["confidence"]), _pct(b["accuracy"])]
                 for b in cal["bins"] if b["n"]])
    printed = [r for r in metrics["abstention"] if r["threshold"] in PRINTED_THRESHOLDS]
    if metrics["at_threshold"] is not None and metrics["threshold"] not in PRINTED_THRESHOLDS:
        printed = sorted(printed + [metrics["at_threshold"]], key=lambda r: r["threshold"])
    print_table("abstention (abstain when top p < t; shares of found hands)",
                ["t", "grasp answered", "accuracy answered", "none abstained"],
                [[f"{r['threshold']:.2f}", _pct(r["grasp_answered"]), _pct(r["accuracy_answered"]),
                  _pct(r["none_abstained"])] for r in printed])
    top = metrics["mean_top_p"]
    print(f"\nmean top probability: correct {_num(top['correct'])}, wrong {_num(top['wrong'])}, "
          f"none hands {_num(top['none'])}")
    for r in metrics["rejected"]:
        print(f"rejected by the classifier's validation: {r['image']}: {r['error']}")


def summary_line(metrics: dict) -> str:
    """The one-line summary of the targets' figures."""
    acc = metrics["accuracy"]
    unc = metrics["uncertain"]
    return (f"real_grasps ({metrics['model']}): found {metrics['found']}/{metrics['photos']}, accuracy "
            f"{_pct(acc['all']['strict'])} of {acc['all']['n']} found grasp hands (alt half "
            f"{_pct(acc['all']['alt_half'])}), sure labels {_pct(acc['sure']['strict'])} (target 60%; answered "
            f"{_pct(acc['sure_answered']['strict'])} of {acc['sure_answered']['n']}), none->uncertain "
            f"{_pct(unc['none'])} (target 80%; sure none {_pct(unc.get('none_sure'))}), grasp->uncertain {_pct(unc['grasp'])} (target <= 10%), ECE "
            f"{_num(metrics['calibration']['ece'])} (target 0.05)")


def print_comparison(runs: dict[str, dict]) -> None:
    """The targets' figures of several runs side by side."""
    rows = [("sure labels, accuracy (>= 60%)", lambda m: _pct(m["accuracy"]["sure"]["strict"])),
            ("all grasp labels, accuracy", lambda m: _pct(m["accuracy"]["all"]["strict"])),
            ("all grasp labels, alt half", lambda m: _pct(m["accuracy"]["all"]["alt_half"])),
            ("sure labels answered, accuracy", lambda m: _pct(m["accuracy"]["sure_answered"]["strict"])),
            ("none -> uncertain (>= 80%)", lambda m: _pct(m["uncertain"]["none"])),
            ("sure none -> uncertain", lambda m: _pct(m["uncertain"].get("none_sure"))),
            ("grasp -> uncertain (<= 10%)", lambda m: _pct(m["uncertain"]["grasp"])),
            ("ECE (<= 0.05)", lambda m: _num(m["calibration"]["ece"])),
            ("sure, photo names its object: hand alone",
             lambda m: f"{_pct(m['with_object']['hand_alone'])} of {m['with_object']['n']}"),
            ("the same, weighed by the object's affordances", lambda m: _pct(m["with_object"]["with_object"])),
            ("operating point: sure answered", lambda m: _pct(m["risk_coverage"]["operating_point"]["share_answered"])),
            ("operating point: right of answered (>= 85%, answering >= 50%)",
             lambda m: _pct(m["risk_coverage"]["operating_point"]["accuracy_answered"])),
            ("operating point: ECE of answered", lambda m: _num(m["risk_coverage"]["operating_point"]["ece_answered"])),
            ("mean top p, grasp hands", lambda m: _num(np.mean([r["top_p"] for r in m["per_photo"]
                                                                if r["found"] and r["label"] != "none"])))]
    print_table("targets (real photos; found hands)", ["figure", *runs], [[name, *(f(m) for m in runs.values())]
                                                                          for name, f in rows])


def loso_answers(records: list[GraspPhoto], hands: dict[str, Hand]) -> PredictFn:
    """Leave-one-source-out answers of the synthetic model tuned on the other sources (see the module doc)."""
    from handover_drake.grasp.classifier import GraspClassifier
    from handover_drake.grasp.training.real_training import (
        leave_one_source_out,
        real_hands_from_photos,
    )
    from handover_drake.grasp.training.train import (
        synthetic_replay,
        train_synthetic_model,
    )

    shipped = GraspClassifier.load_default()
    if "real_hands" in shipped.metadata:  # tuned on the photos: rebuild the synthetic model it started from
        base, replay = train_synthetic_model(progress=False)
    else:
        base, replay = shipped, synthetic_replay()
    real = real_hands_from_photos(records, hands)
    return answers_predict_fn(leave_one_source_out(base, real, replay)["answers"], real)


def add_data_arguments(parser: argparse.ArgumentParser, tiny: bool = True, out: Path = Path("out/real_grasps")) -> None:
    """--shared, --out (default ``out``), --keypoints-cache, --backend and (``tiny``) --tiny (shared with
    ``real_vs_synthetic.py``, ``photo_retarget.py`` and ``preregistered_grasps.py``)."""
    parser.add_argument("--shared", type=Path, default=DEFAULT_SHARED,
                        help=f"folder holding real_grasps/ and real_hands/ (default {DEFAULT_SHARED})")
    parser.add_argument("--out", type=Path, default=out, help=f"output folder (default {out})")
    parser.add_argument("--keypoints-cache", type=Path, default=None,
                        help="the backend's keypoints per photo, keyed by photo: only photos it lacks are detected and "
                             "added (default <out>/keypoints.npz, --tiny too)")
    parser.add_argument("--backend", choices=PHOTO_BACKENDS, default=DEFAULT_PHOTO_BACKEND,
                        help=f"the hand keypoint backend (default {DEFAULT_PHOTO_BACKEND})")
    if tiny:
        parser.add_argument("--tiny", action="store_true", help=f"a smoke run of seconds (the first {TINY_PHOTOS} "
                            "photos, results into <out>/tiny): checks that it runs, its figures mean nothing")


def hands_or_exit(parser: argparse.ArgumentParser, args: argparse.Namespace) -> tuple[list[GraspPhoto], dict[str, Hand]]:
    """``load_hands(args)``, or the benchmark exits 2 with the reason (no ../shared, no MediaPipe, a cache of
    another backend) through ``parser.exit``."""
    try:
        return load_hands(args)
    except (SetupError, FileNotFoundError, ValueError) as exc:
        parser.exit(2, f"error: {exc}\n")


def load_hands(args: argparse.Namespace) -> tuple[list[GraspPhoto], dict[str, Hand]]:
    """The labelled photos and their hands, for ``add_data_arguments``' arguments; SetupError if unavailable.
    ``--tiny`` reads the full run's keypoints cache (``detect_keypoints`` adds to it, never drops a photo) and
    moves ``args.out`` to ``<out>/tiny``."""
    records = load_labels(args.shared)
    cache = args.keypoints_cache or args.out / "keypoints.npz"
    if getattr(args, "tiny", False):
        records, args.out = records[:TINY_PHOTOS], args.out / "tiny"
    return records, detect_keypoints(records, cache, args.backend)


def adapt_by_source(records: list[GraspPhoto], hands: dict[str, Hand]) -> dict:
    """Leave-one-out within each source of the shipped model adapted on the source's other grasp hands."""
    from handover_drake.grasp.classifier import GraspClassifier
    from handover_drake.grasp.training.real_training import real_hands_from_photos

    classifier = GraspClassifier.load_default()
    real = real_hands_from_photos(records, hands)
    grasp = real.subset(real.is_grasp)
    rows = []
    for i, (source, label) in enumerate(zip(grasp.sources, grasp.labels)):
        others = [j for j, s in enumerate(grasp.sources) if s == source and j != i]
        if not others:
            continue
        adapted = classifier.adapt(grasp.keypoints[others], [grasp.labels[j] for j in others])
        rows.append({"source": source, "label": label, "shots": len(others),
                     "before": str(classifier.predict(grasp.keypoints[i])[0][0]) == label,
                     "after": str(adapted.predict(grasp.keypoints[i])[0][0]) == label})
    print_table("adapted to each source (leave one out within the source; grasp hands)",
                ["source", "hands", "no adaptation", "adapted on the others"],
                [[s, sum(r["source"] == s for r in rows), _pct(_mean([r["before"] for r in rows if r["source"] == s])),
                  _pct(_mean([r["after"] for r in rows if r["source"] == s]))]
                 for s in sorted({r["source"] for r in rows})]
                + [["all", len(rows), _pct(_mean([r["before"] for r in rows])), _pct(_mean([r["after"] for r in rows]))]])
    return {"rows": rows, "before": _mean([r["before"] for r in rows]), "after": _mean([r["after"] for r in rows])}


def gate_loso_predict_fn(classifier, records: list[GraspPhoto], hands: dict[str, Hand]) -> PredictFn:
    """``classifier``'s probabilities and uncertain answers, its grasp gate replaced by the gate fitted on
    the other sources for each source's hands (``gate_training.leave_one_source_out_gate``)."""
    from handover_drake.grasp.training.gate_training import leave_one_source_out_gate, synthetic_gate_hands
    from handover_drake.grasp.training.real_training import real_hands_from_photos

    real = real_hands_from_photos(records, hands)
    _, gated = leave_one_source_out_gate(real, synthetic_gate_hands())
    _, probabilities, uncertain = classifier.with_calibration(classifier.calibration.with_gate(None)).classify(
        real.keypoints)
    answers = {image: (p, bool(u or g)) for image, p, u, g in zip(real.images, probabilities, uncertain, gated)}
    return answers_predict_fn(answers, real)


def plausibility_loso(records: list[GraspPhoto], hands: dict[str, Hand]) -> dict[str, str | None]:
    """{image: reason or None} of every found hand by the skeleton plausibility test fitted on the other sources
    (``grasp.training.plausibility_training.leave_one_source_out_reasons``)."""
    from handover_drake.grasp.training.plausibility_training import (
        leave_one_source_out_reasons,
        photo_measures,
        synthetic_floor,
    )

    photos = photo_measures(records, hands)
    return dict(zip(photos.images, leave_one_source_out_reasons(photos, synthetic_floor())))


def with_plausibility(predict_fn: PredictFn, reasons: dict[str, str | None], records: list[GraspPhoto],
                      hands: dict[str, Hand]) -> PredictFn:
    """``predict_fn`` with the hands whose skeleton the plausibility test declines (``reasons``) uncertain."""
    index = {np.asarray(hands[r.image].right_hand(), dtype=float).tobytes(): r.image
             for r in records if hands[r.image].found}

    def predict(keypoints):
        probabilities, uncertain = predict_fn(keypoints)
        declined = [reasons.get(index.get(np.asarray(k, dtype=float).tobytes())) is not None for k in keypoints]
        return probabilities, np.asarray(uncertain, dtype=bool) | np.array(declined, dtype=bool)

    return predict


def print_plausibility(reasons: dict[str, str | None], records: list[GraspPhoto]) -> dict:
    """The hands the plausibility test declined (leave-one-source-out), and the shares per label kind."""
    by_image = {r.image: r for r in records}
    declined = {image: reason for image, reason in reasons.items() if reason is not None}
    print_table("skeleton plausibility, leave-one-source-out: declined hands",
                ["photo", "label", "confidence", "reason"],
                [[Path(image).name, by_image[image].label, by_image[image].confidence, reason]
                 for image, reason in sorted(declined.items())])
    grasp = [image for image in reasons if by_image[image].label != "none"]
    none = [image for image in reasons if by_image[image].label == "none"]
    out = {"declined": declined, "grasp_declined": sum(i in declined for i in grasp), "grasp": len(grasp),
           "none_declined": sum(i in declined for i in none), "none": len(none)}
    print(f"declined {out['none_declined']} of {out['none']} none hands and {out['grasp_declined']} of "
          f"{out['grasp']} grasp hands")
    return out


def angle_regression_loso(records: list[GraspPhoto], hands: dict[str, Hand], moved: bool = False) -> PredictFn:
    """The angle-feature regression (``grasp.training.angle_regression``) fitted on synthetic grasps and the other
    sources' grasp hands, its "uncertain" the grasp gate fitted on the other sources. ``moved``: the synthetic
    grasps of the generator moved toward the other sources' grasp hands (``grasp.training.toward_real``)."""
    from handover_drake.grasp.training.angle_regression import leave_one_source_out_angles, synthetic_grasps
    from handover_drake.grasp.training.gate_training import leave_one_source_out_gate, synthetic_gate_hands
    from handover_drake.grasp.training.real_training import real_hands_from_photos

    real = real_hands_from_photos(records, hands)
    probabilities = leave_one_source_out_angles(real, None if moved else synthetic_grasps())
    _, gated = leave_one_source_out_gate(real, synthetic_gate_hands())
    return answers_predict_fn({image: (probabilities[image], bool(g)) for image, g in zip(real.images, gated)}, real)


def risk_coverage(metrics: dict, target: float = OPERATING_ACCURACY, min_share: float = 0.5) -> dict:
    """Accuracy of the answered sure grasp hands against the share answered (answering the most probable first,
    the hands the model calls uncertain never), and the operating point chosen leave-one-source-out: each source's
    hands answered when their top probability reaches the threshold that, on the other sources, gives the
    highest accuracy among the thresholds answering at least ``min_share`` of them (``target`` the first that
    reaches it)."""
    rows = [r for r in metrics["per_photo"] if r["found"] and r["label"] != "none" and r["confidence"] in SURE]
    ranked = sorted((r for r in rows if not r["uncertain"]), key=lambda r: -r["top_p"])
    curve = [{"coverage": (k + 1) / len(rows), "accuracy": float(np.mean([r["correct"] for r in ranked[:k + 1]]))}
             for k in range(len(ranked))]
    answered = []
    for source in sorted({r["source"] for r in rows}):
        others = [r for r in rows if r["source"] != source]
        best, best_t = -1.0, THRESHOLDS[0]
        for t in THRESHOLDS:
            taken = [r for r in others if not r["uncertain"] and r["top_p"] >= t]
            if len(taken) < min_share * len(others) or not taken:
                break
            accuracy = float(np.mean([r["correct"] for r in taken]))
            if accuracy > best + 1e-12:
                best, best_t = accuracy, t
            if accuracy >= target:
                break
        answered += [(r, best_t) for r in rows if r["source"] == source and not r["uncertain"] and r["top_p"] >= best_t]
    picked = [r for r, _ in answered]
    return {"curve": curve, "sure_grasp_hands": len(rows),
            "operating_point": {"answered": len(picked), "share_answered": _mean([1.0] * len(picked) + [0.0] * (
                len(rows) - len(picked))), "accuracy_answered": _mean([r["correct"] for r in picked]),
                "thresholds": sorted({t for _, t in answered}), "ece_answered": calibration(picked)["ece"]}}


def plot_risk_coverage(runs: dict[str, dict], path: Path, title: str) -> Path:
    """The risk-coverage curves of the runs as a PNG, with each run's operating point."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.6, 4.0))
    for name, metrics in runs.items():
        rc = metrics["risk_coverage"]
        line, = ax.plot([c["coverage"] for c in rc["curve"]], [c["accuracy"] for c in rc["curve"]], label=name)
        op = rc["operating_point"]
        if op["accuracy_answered"] is not None:
            ax.plot(op["share_answered"], op["accuracy_answered"], "o", color=line.get_color())
    ax.axhline(OPERATING_ACCURACY, color="k", ls=":", lw=1)
    ax.axvline(0.5, color="k", ls=":", lw=1)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("share of the sure grasp hands answered")
    ax.set_ylabel("accuracy of the answered")
    ax.set_title(title + "\ndots: operating point chosen leave-one-source-out", fontsize=8)
    ax.legend(fontsize=6)
    return _save(fig, path)


# The object a photo shows, from its label's note (the first keyword found), as OBJECT_AFFORDANCES names it.
NOTE_OBJECTS: tuple[tuple[str, str], ...] = (
    ("mug", "mug"), ("pen", "pen"), ("dart", "pen"), ("ball", "ball"), ("orange", "fruit"), ("apple", "fruit"),
    ("pineapple", "fruit"), ("bottle", "bottle"), ("can", "can"), ("cup", "cup"), ("glass", "glass"),
    ("handle", "handle"), ("knife", "handle"), ("spatula", "handle"), ("ladle", "handle"), ("bar", "handle"),
    ("lid", "lid"), ("phone", "phone"), ("spoon", "utensil"), ("utensil", "utensil"), ("card", "card"),
    ("plate", "plate"), ("bowl", "plate"))


def note_object(note: str) -> str | None:
    """The object (an ``OBJECT_AFFORDANCES`` key) a label's note names, or None."""
    import re

    words = set(re.findall(r"[a-z]+", note.lower()))
    return next((name for word, name in NOTE_OBJECTS if word in words), None)


def with_object(metrics: dict, records: list[GraspPhoto]) -> dict:
    """Forced top-1 on the sure grasp hands whose photo names an object: the hand alone and weighed by the
    object's afforded topologies (``grasp.affordances``)."""
    from handover_drake.grasp.affordances import weigh_by_object

    notes = {r.image: note_object(r.note) for r in records}
    rows = [r for r in metrics["per_photo"] if r["found"] and r["label"] != "none" and r["confidence"] in SURE
            and notes[r["image"]] is not None]
    if not rows:
        return {"n": 0, "hand_alone": None, "with_object": None}
    p = np.array([[r["probabilities"][t] for t in TOPOLOGIES] for r in rows])
    weighed = weigh_by_object(p, [notes[r["image"]] for r in rows]).argmax(axis=1)
    return {"n": len(rows), "hand_alone": _mean([r["correct"] for r in rows]),
            "with_object": _mean([TOPOLOGIES[k] == r["label"] for k, r in zip(weighed, rows)])}


def _held_out_predict_fn(model: Path | None, records: list[GraspPhoto], hands: dict[str, Hand]) -> tuple[PredictFn, bool]:
    """(predict_fn, whether its gate is refitted leave-one-source-out) of the classifier in ``model``
    (default: the shipped one); ValueError for a classifier tuned on the photos."""
    from handover_drake.grasp.classifier import DEFAULT_MODEL_PATH, GraspClassifier

    path = model or DEFAULT_MODEL_PATH
    classifier = GraspClassifier.load(path)
    if "real_hands" in classifier.metadata:
        raise ValueError(f"{path} was tuned on real photos: scoring it on them is no held-out figure; use --loso")
    gate = classifier.calibration.gate
    if gate is not None and gate.real_hands > 0:  # a gate fitted on the photos
        return gate_loso_predict_fn(classifier, records, hands), True
    return classifier_predict_fn(classifier), False


def run(records, hands, predict_fn: PredictFn, name: str, args) -> dict:
    metrics = score(records, hands, predict_fn, args.threshold)
    metrics.update(model=name, shared=str(args.shared))
    return metrics


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_data_arguments(parser)
    parser.add_argument("--model", type=Path, default=None,
                        help="grasp classifier weights (default: the paper MLP's shipped weights); never fitted on these photos")
    parser.add_argument("--loso", action="store_true", help="leave-one-source-out tuning on the real photos")
    parser.add_argument("--before", type=Path, default=None, help="also score this older model, as is")
    parser.add_argument("--threshold", type=float, default=None,
                        help="also tabulate abstaining when the top probability is below P")
    parser.add_argument("--no-angles", action="store_true",
                        help="leave out the angle-feature regression (fitted leave-one-source-out)")
    parser.add_argument("--moved-generator", action="store_true",
                        help="also the angle regression on the generator moved toward the other sources' hands "
                             "(grasp.training.toward_real)")
    parser.add_argument("--no-plausibility", action="store_true",
                        help="score without the skeleton plausibility test (by default refitted leave-one-source-out)")
    parser.add_argument("--adapt-by-source", action="store_true",
                        help="also adapt the shipped model to each source (leave one out within it)")
    args = parser.parse_args(argv)
    if args.threshold is not None and not 0.0 <= args.threshold <= 1.0:
        parser.error(f"--threshold must be in [0, 1], got {args.threshold}")
    if args.loso and args.model:
        parser.error("--loso tunes the synthetic model itself; it takes no --model")
    try:
        records, hands = load_hands(args)
        runs = {}
        if args.before:
            runs["before"] = run(records, hands, _held_out_predict_fn(args.before, records, hands)[0],
                                 f"before: {args.before}", args)
        predict_fn, gate_loso = ((loso_answers(records, hands), False) if args.loso
                                 else _held_out_predict_fn(args.model, records, hands))
    except (SetupError, FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    name = "leave-one-source-out" if args.loso else str(args.model or "paper MLP (the shipped weights)") + (
        " (gate leave-one-source-out)" if gate_loso else "")
    if not args.no_plausibility:
        reasons = plausibility_loso(records, hands)
        runs["without plausibility"] = run(records, hands, predict_fn, f"{name}, no plausibility test", args)
        predict_fn = with_plausibility(predict_fn, reasons, records, hands)
        name += ", plausibility test leave-one-source-out"
    metrics = runs["after"] = run(records, hands, predict_fn, name, args)
    if not args.no_plausibility:
        metrics["plausibility"] = print_plausibility(reasons, records)
    if not args.no_angles:
        angles = angle_regression_loso(records, hands)
        runs["angles"] = run(records, hands, angles if args.no_plausibility else
                             with_plausibility(angles, reasons, records, hands),
                             "angle regression, leave-one-source-out" + (
                                 "" if args.no_plausibility else ", plausibility test"), args)
        if args.moved_generator:
            moved = angle_regression_loso(records, hands, moved=True)
            runs["angles_moved"] = run(records, hands, moved if args.no_plausibility else
                                       with_plausibility(moved, reasons, records, hands),
                                       "angle regression, generator moved toward the other sources", args)
    for m in runs.values():
        if "per_photo" in m:
            m["risk_coverage"] = risk_coverage(m)
            m["with_object"] = with_object(m, records)
    title = f"{len(records)} real photos, {name}"
    figures = [plot_confusion(metrics, args.out / "confusion.png", title),
               plot_reliability(metrics, args.out / "reliability.png", title),
               plot_abstention(metrics, args.out / "abstention.png", title),
               plot_risk_coverage({m["model"]: m for m in runs.values() if "risk_coverage" in m},
                                  args.out / "risk_coverage.png", f"{len(records)} real photos, sure grasp labels")]
    write_text_atomic(args.out / "results.json", json.dumps(runs, indent=1) + "\n")
    print_report(metrics)
    if len(runs) > 1:
        print_comparison({m["model"]: m for m in runs.values()})
    if args.adapt_by_source:
        runs["adapt_by_source"] = adapt_by_source(records, hands)
        write_text_atomic(args.out / "results.json", json.dumps(runs, indent=1) + "\n")
    print(f"\nwrote {args.out / 'results.json'}, " + ", ".join(map(str, figures)))
    print(summary_line(metrics) + "".join(
        f"; {key}: sure {_pct(m['accuracy']['sure']['strict'])}, operating point answers "
        f"{_pct(m['risk_coverage']['operating_point']['share_answered'])} at "
        f"{_pct(m['risk_coverage']['operating_point']['accuracy_answered'])}, "
        f"none->uncertain {_pct(m['uncertain']['none'])}"
        for key, m in runs.items() if key in ("after", "angles", "angles_moved")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
