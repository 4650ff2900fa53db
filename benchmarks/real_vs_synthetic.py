"""Real MediaPipe keypoints against the synthetic training grasps, feature by feature.

    .venv-vision/bin/python benchmarks/real_vs_synthetic.py [--shared ../shared] [--out out/real_grasps]
        [--keypoints-cache FILE]

Real: the hands MediaPipe finds on ``../shared/real_grasps`` (the keypoints cache of
``real_grasps.py``, detected again only when missing), mirrored to right hands, grouped
by label (``none`` included). Synthetic: the human part of the shipped model's training
set (``grasp.training.train.default_model_data``: 6,000 grasps of 400 persons, half of
them seen through the MediaPipe-like observation model), grouped by topology. One function computes the features
of both (``grasp.training.pose_features.hand_features``: flexion per finger joint, thumb opposition,
abduction and flexion, spread, aperture, depth ratio, thickness).

Also counted: hands whose fingers bend away from the palm (mean MCP + PIP flexion < 0),
i.e. seen with the palm side flipped (wrong handedness, or MediaPipe's depth inverted).

Per feature: real mean±sd per label next to synthetic mean±sd per topology, the gap
d = (real mean - synthetic mean) / synthetic sd, and the share of real hands outside the
synthetic central 95 %. Then the features ranked by their mean |d| over the six
topologies, and the topologies by theirs. Last, per bone, the median length (palm sizes) of
the real hands against the synthetic ones before and after they are given the detector's
proportions (``angle_regression.detector_proportions``, what the ``angles`` model trains on). And the
generator moved toward the real grasp hands per topology (``grasp.training.toward_real``): per moved feature
and topology the real hands' mean |d| against the angle model's synthetic grasps before, after the move toward
all of them (in-sample), and leave-one-source-out (each source against the move toward the others). Writes ``real_vs_synthetic.json`` into
``--out``; the last printed line is a one-line summary.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from tqdm import tqdm
from real_grasps import add_data_arguments, hands_or_exit, print_table

from handover_drake.files import write_text_atomic
from handover_drake.grasp import TOPOLOGIES
from handover_drake.grasp.training.pose_features import FEATURES, LONG_FINGERS, hand_features
from handover_drake.grasp.training.toward_real import MOVED_FEATURES, move_toward_real

def bends_backwards(features: dict[str, np.ndarray]) -> np.ndarray:
    """(N,) bool: the mean MCP + PIP flexion of the four fingers is negative (palm side flipped)."""
    return np.mean([features[f"{f}_{j}"] for f in LONG_FINGERS for j in ("mcp", "pip")], axis=0) < 0.0


def synthetic_training_grasps() -> tuple[np.ndarray, np.ndarray]:
    """The human grasps of the shipped model's training set: keypoints (N, 21, 3), topology indices (N,)."""
    from handover_drake.grasp.training.train import default_model_data

    keypoints, targets, config = default_model_data()
    human = config.n_per_class * len(TOPOLOGIES)  # the human grasps come first, then Schunk variants and gestures
    return keypoints[:human], targets[:human].argmax(axis=1)


def _stats(values: np.ndarray) -> dict:
    return {"n": int(values.size), "mean": float(values.mean()) if values.size else None,
            "sd": float(values.std(ddof=1)) if values.size > 1 else None}


def compare(real: dict[str, dict[str, np.ndarray]], synthetic: dict[str, dict[str, np.ndarray]]) -> dict:
    """Per feature and label: real and synthetic stats, the gap d and the share of real values outside the
    synthetic central 95 % (``none`` and "grasp" (all real grasp labels) against the synthetic "all")."""
    result = {}
    for name in FEATURES:
        rows = {}
        for label, values in real.items():
            syn = synthetic[label if label in synthetic else "all"][name]
            r = values[name]
            lo, hi = np.percentile(syn, [2.5, 97.5])
            rows[label] = {"real": _stats(r), "synthetic": _stats(syn),
                           "d": float((r.mean() - syn.mean()) / syn.std(ddof=1)) if r.size else None,
                           "outside": float(np.mean((r < lo) | (r > hi))) if r.size else None}
        result[name] = rows
    return result


def rank(comparison: dict) -> tuple[list[tuple[str, float, str]], list[tuple[str, float]]]:
    """Features by mean |d| over the topologies (with their worst topology), and topologies by mean |d|."""
    def gaps(name: str) -> dict[str, float]:
        return {t: abs(comparison[name][t]["d"]) for t in TOPOLOGIES if comparison[name][t]["d"] is not None}

    features = sorted(((name, float(np.mean(list(gaps(name).values()))), max(gaps(name), key=gaps(name).get))
                       for name in FEATURES if gaps(name)), key=lambda x: -x[1])
    topologies = sorted(((t, float(np.mean([gaps(name)[t] for name in FEATURES if t in gaps(name)])))
                         for t in TOPOLOGIES if any(t in gaps(name) for name in FEATURES)), key=lambda x: -x[1])
    return features, topologies


def _mean_sd(s: dict, digits: int) -> str:
    if s["mean"] is None:
        return "-"
    return f"{s['mean']:.{digits}f}±{s['sd']:.{digits}f}" if s["sd"] is not None else f"{s['mean']:.{digits}f}"


def print_comparison(comparison: dict) -> None:
    """One table per feature, then the rankings."""
    for name, title in FEATURES.items():
        digits = 0 if "(deg)" in title else 2
        rows = []
        for label, row in comparison[name].items():
            syn_label = label if label in TOPOLOGIES else "all"
            rows.append([label, row["real"]["n"], _mean_sd(row["real"], digits), syn_label,
                         _mean_sd(row["synthetic"], digits), "-" if row["d"] is None else f"{row['d']:+.1f}",
                         "-" if row["outside"] is None else f"{100 * row['outside']:.0f}%"])
        print_table(f"{name}: {title}", ["real label", "n", "real mean±sd", "synthetic", "synthetic mean±sd",
                                         "d", "outside 95%"], rows)
    features, topologies = rank(comparison)
    print_table("features by mean |d| over the topologies", ["feature", "mean |d|", "worst topology", "its d"],
                [[name, f"{gap:.1f}", worst, f"{comparison[name][worst]['d']:+.1f}"] for name, gap, worst in features])
    print_table("topologies by mean |d| over the features", ["topology", "real n", "mean |d|"],
                [[t, comparison["aperture"][t]["real"]["n"], f"{gap:.1f}"] for t, gap in topologies])


def bone_length_gaps(real_keypoints: np.ndarray, synthetic_keypoints: np.ndarray) -> dict:
    """Per bone, the median length in palm sizes of the real hands and of the synthetic ones, before and after
    the synthetic hands are given the detector's proportions (``angle_regression.detector_proportions``, as the
    angle-feature model is trained), with the gap d in synthetic sds."""
    from handover_drake.grasp.training.angle_regression import _log_bone_lengths, detector_proportions, reproportion
    from handover_drake.hand.keypoints import BONES, KEYPOINT_NAMES

    moved = reproportion(synthetic_keypoints, detector_proportions(real_keypoints, synthetic_keypoints))
    real, before, after = (np.exp(_log_bone_lengths(k)) for k in (real_keypoints, synthetic_keypoints, moved))
    rows = {}
    for i, (a, b) in enumerate(BONES):
        gap = lambda syn: float((np.median(real[:, i]) - np.median(syn[:, i])) / (syn[:, i].std() + 1e-9))  # noqa: E731
        rows[f"{KEYPOINT_NAMES[a]}-{KEYPOINT_NAMES[b]}"] = {
            "real": float(np.median(real[:, i])), "synthetic": float(np.median(before[:, i])), "d_before": gap(before),
            "synthetic_after": float(np.median(after[:, i])), "d_after": gap(after)}
    return rows


def print_bone_lengths(bones: dict) -> None:
    print_table("bone lengths (median, palm sizes): real against synthetic, before and after the detector's "
                "proportions", ["bone", "real", "synthetic", "d", "after", "d after"],
                [[name, f"{r['real']:.2f}", f"{r['synthetic']:.2f}", f"{r['d_before']:+.1f}",
                  f"{r['synthetic_after']:.2f}", f"{r['d_after']:+.1f}"] for name, r in bones.items()])


def _z_gaps(keypoints: np.ndarray, labels: np.ndarray, synthetic) -> np.ndarray:
    """(N, F) |real - synthetic median| / synthetic sd of each moved feature, against the hands' own topology."""
    real = hand_features(keypoints)
    syn = hand_features(synthetic.keypoints[synthetic.human])
    syn_labels = synthetic.labels[synthetic.human]
    out = np.zeros((len(labels), len(MOVED_FEATURES)))
    for j, name in enumerate(MOVED_FEATURES):
        for t in np.unique(labels):
            mine, values = labels == t, syn[name][syn_labels == t]
            out[mine, j] = np.abs(real[name][mine] - np.median(values)) / values.std(ddof=1)
    return out


def moved_generator_gaps(keypoints: np.ndarray, labels: np.ndarray, sources: np.ndarray) -> dict:
    """The moved features' gaps (|d| per hand in synthetic sds, against its topology) of the real grasp hands to the
    angle model's synthetic grasps (``angle_regression.synthetic_grasps``) before and after the generator is moved
    toward real hands (``grasp.training.toward_real``): moved toward all of them (in-sample: how far the move
    goes) and leave-one-source-out (each source's hands against the generator moved toward the other sources
    only: whether it carries over)."""
    from handover_drake.grasp.training.angle_regression import synthetic_grasps

    before = _z_gaps(keypoints, labels, synthetic_grasps())
    in_sample = _z_gaps(keypoints, labels, synthetic_grasps(table=move_toward_real(keypoints, labels)))
    held_out = np.zeros_like(before)
    for source in tqdm(sorted(set(sources)), desc="moved, leave-one-source-out", leave=False):
        held = sources == source
        table = move_toward_real(keypoints[~held], labels[~held])
        held_out[held] = _z_gaps(keypoints[held], labels[held], synthetic_grasps(table=table))
    rows = {name: {t: {"before": float(before[labels == k, j].mean()),
                       "in_sample": float(in_sample[labels == k, j].mean()),
                       "held_out": float(held_out[labels == k, j].mean())}
                   for k, t in enumerate(TOPOLOGIES) if np.any(labels == k)}
            for j, name in enumerate(MOVED_FEATURES)}
    return {"per_feature": rows, "mean": {"before": float(before.mean()), "in_sample": float(in_sample.mean()),
                                          "held_out": float(held_out.mean())}}


def print_moved_gaps(gaps: dict) -> None:
    rows = []
    for name, per in gaps["per_feature"].items():
        rows.append([name, *(f"{per[t]['before']:.1f}>{per[t]['in_sample']:.1f}/{per[t]['held_out']:.1f}"
                             if t in per else "-" for t in TOPOLOGIES),
                     f"{np.mean([r['before'] for r in per.values()]):.2f}",
                     f"{np.mean([r['held_out'] for r in per.values()]):.2f}"])
    print_table("the generator moved toward the real hands (grasp.training.toward_real): mean |d| of the real hands "
                "per feature and topology, before > moved toward all / moved toward the other sources only",
                ["feature", *TOPOLOGIES, "before", "held out"], rows)
    m = gaps["mean"]
    print(f"mean |d| over the moved features and hands: before {m['before']:.2f}, moved toward all "
          f"{m['in_sample']:.2f}, leave-one-source-out {m['held_out']:.2f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_data_arguments(parser)
    args = parser.parse_args(argv)
    records, hands = hands_or_exit(parser, args)
    found = [r for r in records if hands[r.image].found]
    labels = np.array([r.label for r in found])
    real_keypoints = np.array([hands[r.image].right_hand() for r in found])
    real_all = hand_features(real_keypoints)
    real = {label: {k: v[labels == label] for k, v in real_all.items()} for label in (*TOPOLOGIES, "none")}
    real["grasp"] = {k: v[labels != "none"] for k, v in real_all.items()}
    keypoints, topology = synthetic_training_grasps()
    syn_all = hand_features(keypoints)
    synthetic = {t: {k: v[topology == i] for k, v in syn_all.items()} for i, t in enumerate(TOPOLOGIES)}
    synthetic["all"] = syn_all
    comparison = compare(real, synthetic)
    bones = bone_length_gaps(real_keypoints, keypoints)
    grasp = labels != "none"
    moved = moved_generator_gaps(real_keypoints[grasp], np.array([TOPOLOGIES.index(x) for x in labels[grasp]]),
                                 np.array([r.source for r in found])[grasp])
    backwards = [r.image for r, b in zip(found, bends_backwards(real_all)) if b]
    syn_backwards = float(bends_backwards(syn_all).mean())
    write_text_atomic(args.out / "real_vs_synthetic.json",
                      json.dumps({"real_hands": len(found), "synthetic_grasps": len(keypoints),
                                  "features": FEATURES, "comparison": comparison, "bends_backwards": backwards,
                                  "synthetic_bends_backwards": syn_backwards,
                                  "bone_lengths": bones, "moved_generator": moved}, indent=1) + "\n")
    print_comparison(comparison)
    print_bone_lengths(bones)
    print_moved_gaps(moved)
    print(f"\nfingers bending away from the palm (mean MCP+PIP flexion < 0): real {len(backwards)}/{len(found)} "
          f"({', '.join(backwards)}); synthetic {100 * syn_backwards:.1f}%")
    features, topologies = rank(comparison)
    print(f"\nwrote {args.out / 'real_vs_synthetic.json'}")
    top = ", ".join(f"{name} {gap:.1f} (worst {worst})" for name, gap, worst in features[:4])
    print(f"real_vs_synthetic: {int((labels != 'none').sum())} real grasp hands vs {len(keypoints)} synthetic; "
          f"largest gaps (mean |d|): {top}; most distant topology {topologies[0][0]} "
          f"(mean |d| {topologies[0][1]:.1f}), nearest {topologies[-1][0]} ({topologies[-1][1]:.1f}); "
          f"{len(backwards)}/{len(found)} real hands bend backwards; bone lengths mean |d| "
          f"{np.mean([abs(r['d_before']) for r in bones.values()]):.1f} -> "
          f"{np.mean([abs(r['d_after']) for r in bones.values()]):.1f} with the detector's proportions; "
          f"generator moved toward the real hands: joint features' mean |d| {moved['mean']['before']:.2f} -> "
          f"{moved['mean']['held_out']:.2f} leave-one-source-out ({moved['mean']['in_sample']:.2f} in-sample)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
