"""Grasp-recognition figures: accuracy (random split, unseen individuals, Schunk hand), ablation, speed.

    .venv/bin/python benchmarks/grasp_accuracy.py --figure docs/figures/grasp_confusion_matrix.png   # ~8 min
    .venv/bin/python benchmarks/grasp_accuracy.py --epochs 50 --schunk-per-class 20   # quicker look

Everything runs on one CPU thread (torch.set_num_threads(1)). Data: the paper's size,
600 synthetic poses of 10 persons (seed 0). The Schunk-hand figure uses 50 WAITING
variants per topology drawn with ``SCHUNK_TEST_SEED`` (habits never seen in training),
scored by the shipped model (trained on humans + Schunk variants of other habits) and,
for the domain gap, by the paper-protocol model trained on humans only.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
import torch

from handover_drake.grasp.classifier import GraspClassifier
from handover_drake.grasp.training.dataset import make_dataset
from handover_drake.grasp.training.schunk_data import (
    SCHUNK_TEST_SEED,
    schunk_waiting_keypoints,
)
from handover_drake.grasp.training.train import (
    TrainConfig,
    leave_individuals_out,
    plot_confusion_matrix,
    random_split_protocol,
    scores,
)
from handover_drake.hand.topologies import TOPOLOGIES


def latency_ms(classifier: GraspClassifier, keypoints: np.ndarray, repeats: int) -> float:
    classifier.predict(keypoints)  # warm up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        classifier.predict(keypoints)
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def per_class(result: dict) -> str:
    return " ".join(f"{code} {result['per_class'][code]:.2f}" for code in TOPOLOGIES)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--epochs", type=int, default=TrainConfig.epochs)
    parser.add_argument("--schunk-per-class", type=int, default=50)
    parser.add_argument("--figure", default=None,
                        help="also draw the leave-individuals-out confusion matrix into this PNG")
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = TrainConfig(epochs=args.epochs)
    dataset = make_dataset(config.n_per_class, config.persons, config.seed)
    print(f"data: {len(dataset)} synthetic poses, {config.persons} persons; {config.epochs} epochs, "
          f"batch {config.batch_size}, Adam lr {config.learning_rate}, preprocessing {config.preprocessing}")

    start = time.perf_counter()
    model, random_split = random_split_protocol(dataset, config)
    train_seconds = time.perf_counter() - start
    test = random_split["test"]
    print(f"random split (paper): train {random_split['train_accuracy']:.3f}  validation "
          f"{random_split['validation_accuracy']:.3f}  test {test['accuracy']:.3f} (n={test['n']})  "
          f"[5 models in {train_seconds:.1f} s, {train_seconds / 5:.1f} s per model]")

    lio = {}
    for name in ("canonical", "palm_frame", "raw"):
        lio[name] = leave_individuals_out(dataset, replace(config, preprocessing=name))
        print(f"leave-individuals-out, {name:10s}: {lio[name]['accuracy']:.3f}  ({per_class(lio[name])})")
    diverse = leave_individuals_out(make_dataset(config.n_per_class, 30, config.seed), replace(config, persons=30))
    print(f"leave-individuals-out, canonical, same 600 poses from 30 persons: {diverse['accuracy']:.3f}")
    print(f"confusion (canonical, leave-individuals-out; rows true {TOPOLOGIES}):")
    for code, row in zip(TOPOLOGIES, lio["canonical"]["confusion_matrix"]):
        print(f"  {code}: {row}")

    if args.figure:
        plot_confusion_matrix(lio["canonical"]["confusion_matrix"], args.figure,
                              f"leave-individuals-out, {len(dataset)} poses, acc {lio['canonical']['accuracy']:.3f}")

    schunk, schunk_labels = schunk_waiting_keypoints(args.schunk_per_class, SCHUNK_TEST_SEED)
    shipped = GraspClassifier.load_default()
    human_only = GraspClassifier(model, config.preprocessing)
    schunk_shipped = scores(schunk_labels, shipped.predict_indices(schunk)[0])
    schunk_zero_shot = scores(schunk_labels, human_only.predict_indices(schunk)[0])
    print(f"Schunk hand, {args.schunk_per_class} WAITING variants per topology (unseen habits): shipped model "
          f"{schunk_shipped['accuracy']:.3f} ({per_class(schunk_shipped)}); human-only model "
          f"{schunk_zero_shot['accuracy']:.3f}")

    one, batch = latency_ms(shipped, dataset.keypoints[0], 300), latency_ms(shipped, np.resize(dataset.keypoints, (1000, 21, 3)), 20)
    print(f"inference (one thread, incl. validation + preprocessing): 1 sample {one:.3f} ms, "
          f"1000 samples {batch:.2f} ms ({1e3 * batch / 1000:.2f} us per sample)")
    print(f"SUMMARY grasp: unseen-individuals {lio['canonical']['accuracy']:.3f} (target 0.97), random-split test "
          f"{test['accuracy']:.3f}, Schunk {schunk_shipped['accuracy']:.3f} (target 0.95; zero-shot "
          f"{schunk_zero_shot['accuracy']:.3f}), raw-63 {lio['raw']['accuracy']:.3f} vs canonical "
          f"{lio['canonical']['accuracy']:.3f}, train {train_seconds / 5:.1f} s/model, 1-sample {one:.3f} ms "
          f"(target 1 ms)")


if __name__ == "__main__":
    main()
