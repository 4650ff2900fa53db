"""Fitting the angle-feature grasp classifier (``grasp.angle_classifier``) on synthetic hands and the labelled photos.

    python -m handover_drake.grasp.training.angle_regression [--shared ../shared] [--synthetic-only]

:func:`fit_angle_regression` fits softmax(W x + b) on standardised ``gate_features`` by L-BFGS
(torch), each hand weighted, with an L2 penalty ``ANGLE_L2`` on W. Training set: synthetic
grasps of new persons (half exact, half seen MediaPipe-like) and the receiver hand's waiting
hands of the training habits (:func:`synthetic_grasps`), and the photos' grasp hands
(their label; ``none`` hands are the gate's); synthetic and real hands carry ``1 - REAL_SHARE``
and ``REAL_SHARE`` of the weight. Fixed settings, not tuned on the photos. The synthetic human
hands are first given the detector's proportions (:func:`detector_proportions`: per bone the
photos' median length over the synthetic one, label-free, from the training photos only).
:func:`leave_one_source_out_angles` is the protocol of its figures on the photos. The command
writes ``grasp/data/grasp_angles.json`` with the grasp gate of the paper's shipped model
(``grasp.training.gate_training``) as its "uncertain" test.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from handover_drake.grasp.angle_classifier import ANGLE_MODEL_PATH, AngleClassifier, AngleRegression
from handover_drake.grasp.gate import gate_features
from handover_drake.grasp.preprocessing import BONE_CHILDREN, BONE_PARENTS, to_palm_frame
from handover_drake.hand.topologies import TOPOLOGIES, TOPOLOGY_TABLE, Topology

ANGLE_L2 = 0.01
REAL_SHARE = 0.5
SYNTHETIC_SEED = 5300
WAITING_PER_CLASS = 100


def fit_angle_regression(keypoints: np.ndarray, labels: np.ndarray, weights: np.ndarray,
                         l2: float = ANGLE_L2) -> AngleRegression:
    """The regression fitted on right-hand keypoints (N, 21, 3), topology indices (N,) and weights (N,)."""
    return AngleRegression(*fit_softmax_regression(gate_features(keypoints), labels, weights, l2))


def fit_softmax_regression(x: np.ndarray, labels: np.ndarray, weights: np.ndarray, l2: float = ANGLE_L2
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(mean, scale (F,), weights (F, 6), bias (6,)) of softmax(W z + b) on the standardised features z of
    ``x`` (N, F), fitted by L-BFGS on the weighted cross-entropy of ``labels`` (N,) plus ``l2`` |W|^2."""
    import torch

    mean, scale = x.mean(axis=0), x.std(axis=0) + 1e-6
    z = torch.tensor((x - mean) / scale, dtype=torch.float64)
    y = torch.as_tensor(np.asarray(labels, dtype=np.int64))
    w = torch.tensor(np.asarray(weights, dtype=float) / np.sum(weights))
    linear = torch.nn.Linear(z.shape[1], len(TOPOLOGIES)).double()
    torch.nn.init.zeros_(linear.weight)
    torch.nn.init.zeros_(linear.bias)
    optimiser = torch.optim.LBFGS(linear.parameters(), max_iter=300, line_search_fn="strong_wolfe")

    def closure():
        optimiser.zero_grad()
        loss = (torch.nn.functional.cross_entropy(linear(z), y, reduction="none") * w).sum()
        loss = loss + l2 * (linear.weight ** 2).sum()
        loss.backward()
        return loss

    optimiser.step(closure)
    return mean, scale, linear.weight.detach().numpy().T.copy(), linear.bias.detach().numpy().copy()


@dataclass(frozen=True)
class SyntheticGrasps:
    """Synthetic keypoints (N, 21, 3), topology indices (N,) and which are human hands (N,) (the rest:
    the receiver hand's)."""

    keypoints: np.ndarray
    labels: np.ndarray
    human: np.ndarray

    def with_proportions(self, factors: np.ndarray | None) -> "SyntheticGrasps":
        """The human hands' bones scaled by ``factors`` (:func:`detector_proportions`; None: as they are)."""
        if factors is None:
            return self
        keypoints = self.keypoints.copy()
        keypoints[self.human] = reproportion(keypoints[self.human], factors)
        return SyntheticGrasps(keypoints, self.labels, self.human)


def synthetic_grasps(n_per_class: int = 100, seed: int = SYNTHETIC_SEED,
                     waiting_per_class: int = WAITING_PER_CLASS,
                     table: tuple[Topology, ...] = TOPOLOGY_TABLE) -> SyntheticGrasps:
    """Synthetic grasps of new persons (the generator's ``table``), half exact, half seen MediaPipe-like, and
    the default receiver hand's WAITING hands of the training habits."""
    from handover_drake.grasp.training.dataset import make_dataset
    from handover_drake.grasp.training.receiver_data import WAITING_TRAIN_SEED, receiver_waiting_keypoints

    exact = make_dataset(n_per_class, max(1, n_per_class // 2), seed, table=table)
    observed = make_dataset(n_per_class, max(1, n_per_class // 2), seed + 1, observe=True, table=table)
    waiting, waiting_labels = receiver_waiting_keypoints(waiting_per_class, WAITING_TRAIN_SEED)
    return SyntheticGrasps(np.concatenate([exact.keypoints, observed.keypoints, waiting]),
                           np.r_[exact.labels, observed.labels, waiting_labels],
                           np.r_[np.ones(len(exact) + len(observed), bool), np.zeros(len(waiting_labels), bool)])


def _log_bone_lengths(keypoints: np.ndarray) -> np.ndarray:
    p = to_palm_frame(np.asarray(keypoints, dtype=float))
    return np.log(np.linalg.norm(p[:, BONE_CHILDREN] - p[:, BONE_PARENTS], axis=-1))


def detector_proportions(detected: np.ndarray, synthetic: np.ndarray) -> np.ndarray:
    """(20,) per bone (``BONES`` order): the detector's median bone length over the synthetic hands' median, both
    in palm sizes (MediaPipe draws the proximal phalanges about half as long as the hand model)."""
    return np.exp(np.median(_log_bone_lengths(detected), axis=0) - np.median(_log_bone_lengths(synthetic), axis=0))


def reproportion(keypoints: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """Keypoints (N, 21, 3) with every bone scaled by ``factors`` (20,), rebuilt from the wrist outwards."""
    keypoints = np.asarray(keypoints, dtype=float)
    bones = (keypoints[:, BONE_CHILDREN] - keypoints[:, BONE_PARENTS]) * np.asarray(factors)[None, :, None]
    out = np.empty_like(keypoints)
    out[:, 0] = keypoints[:, 0]
    out[:, 1:] = keypoints[:, :1] + np.cumsum(bones.reshape(-1, 5, 4, 3), axis=2).reshape(-1, 20, 3)
    return out


def training_set(synthetic: SyntheticGrasps, real_keypoints: np.ndarray, real_labels: np.ndarray,
                 factors: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(keypoints (N, 21, 3), topology indices (N,), weights (N,)) of synthetic grasps (their human hands with
    the detector's proportions ``factors``) and real grasp hands (labels: topology indices), each
    ``REAL_SHARE`` / the rest of the weight (all of it synthetic without real hands)."""
    synthetic = synthetic.with_proportions(factors)
    keypoints, labels = synthetic.keypoints, synthetic.labels
    n_real = len(real_labels)
    share = REAL_SHARE if n_real else 0.0
    weights = np.r_[np.full(len(labels), (1.0 - share) / len(labels)), np.full(n_real, share / max(n_real, 1))]
    return (np.concatenate([keypoints, np.reshape(real_keypoints, (-1, 21, 3))]),
            np.r_[labels, real_labels].astype(np.int64), weights)


def fit_with_real(synthetic: SyntheticGrasps, real_keypoints: np.ndarray, real_labels: np.ndarray,
                  factors: np.ndarray | None = None) -> AngleRegression:
    """The regression on :func:`training_set`'s hands and weights."""
    return fit_angle_regression(*training_set(synthetic, real_keypoints, real_labels, factors))


def grasp_labels(real) -> tuple[np.ndarray, np.ndarray]:
    """(grasp (N,) bool, topology indices (N,), -1 for ``none``) of ``real``'s hands (``real_training.RealHands``)."""
    grasp = real.is_grasp
    return grasp, np.array([TOPOLOGIES.index(label) if g else -1 for label, g in zip(real.labels, grasp)])


def moved_synthetic_grasps(real_keypoints: np.ndarray, real_labels: np.ndarray) -> SyntheticGrasps:
    """:func:`synthetic_grasps` of the generator moved toward the real grasp hands ``real_keypoints`` (N, 21, 3)
    with topology indices ``real_labels`` (N,) (``toward_real.move_toward_real``)."""
    from handover_drake.grasp.training.toward_real import move_toward_real

    return synthetic_grasps(table=move_toward_real(real_keypoints, real_labels))


def leave_one_source_out_angles(real, synthetic: SyntheticGrasps | None = None) -> dict[str, np.ndarray]:
    """{image: probabilities (6,)} of every hand of ``real`` (``real_training.RealHands``) by the regression
    fitted on synthetic grasps (with the proportions of the other sources' hands) and the grasp hands of the
    other sources; the synthetic grasps are ``synthetic``, or (None) the generator moved toward the other
    sources' grasp hands (:func:`moved_synthetic_grasps`)."""
    answers = {}
    grasp, labels = grasp_labels(real)
    for _, held in real.source_folds():
        train = ~held & grasp
        fold = synthetic if synthetic is not None else moved_synthetic_grasps(real.keypoints[train], labels[train])
        factors = detector_proportions(real.keypoints[~held], fold.keypoints[fold.human])
        model = fit_with_real(fold, real.keypoints[train], labels[train], factors)
        answers.update(zip(real.subset(held).images, model.predict_proba(real.keypoints[held])))
    return answers


def main(argv: list[str] | None = None) -> int:
    from handover_drake.grasp.calibration import Calibration
    from handover_drake.grasp.classifier import GraspClassifier
    from handover_drake.grasp.real_photos import SetupError
    from handover_drake.grasp.training.gate_training import load_real_hands

    parser = argparse.ArgumentParser(prog="python -m handover_drake.grasp.training.angle_regression",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--shared", type=Path, default=Path("../shared"), help="folder holding real_grasps/")
    parser.add_argument("--synthetic-only", action="store_true", help="fit without the photos")
    parser.add_argument("--out", type=Path, default=ANGLE_MODEL_PATH, help="where to write the model")
    args = parser.parse_args(argv)
    keypoints, labels, factors = np.zeros((0, 21, 3)), np.zeros(0, int), None
    synthetic = synthetic_grasps()
    if not args.synthetic_only:
        try:
            real = load_real_hands(args.shared)
        except SetupError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        grasp, all_labels = grasp_labels(real)
        keypoints, labels = real.keypoints[grasp], all_labels[grasp]
        factors = detector_proportions(real.keypoints, synthetic.keypoints[synthetic.human])
    regression = fit_with_real(synthetic, keypoints, labels, factors)
    gate = GraspClassifier.load_default().calibration.gate
    classifier = AngleClassifier(regression, Calibration(gate=gate),
                                 {"real_hands": int(len(labels)), "synthetic_seed": SYNTHETIC_SEED, "l2": ANGLE_L2,
                                  "real_share": REAL_SHARE,
                                  "bone_factors": None if factors is None else np.round(factors, 4).tolist()})
    path = classifier.save(args.out)
    print(f"wrote {path}: fitted on synthetic grasps, the receiver's waiting hands and {len(labels)} real grasp hands; "
          f"grasp gate {'on' if gate is not None else 'off'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
