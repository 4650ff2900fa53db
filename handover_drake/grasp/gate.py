"""The grasp gate: is this hand holding a grasp at all? A logistic regression on invariant keypoint features.

The topology MLP's own confidence does not tell a gesture or an empty hand from a grasp on
real photos (its top probability and hidden-feature distance rank them no better than
chance there), so a separate, small model answers that question. It reads
:func:`gate_features` of the keypoints (no MLP feature, so it does not change when the
MLP is retrained) and gives a score, the log-odds that the hand holds a grasp;
below ``threshold`` the classifier answers "uncertain".

Features (:data:`FEATURE_NAMES`, 32), in the palm frame with the palm size as unit
(``preprocessing.to_palm_frame``, so wrist pose and hand size drop out): the three bend
angles of each finger's chain (wrist -> base -> ... -> tip, radians; 15), the thumb tip's
distance to each other fingertip (4), each fingertip's distance to the wrist (5) and its
height along the palm normal (5, palmar side positive), and the distances between
neighbouring long fingertips (3).

:meth:`GraspGate.fit` fits the regression (weighted, L2-penalised, Newton's method) on
standardised features; the threshold is chosen by the caller on validation scores
(``grasp.training.gate_training``). Saved in the classifier's calibration as plain lists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handover_drake.grasp.preprocessing import to_palm_frame
from handover_drake.grasp.validation import validate_keypoints
from handover_drake.hand.keypoints import FINGER_CHAINS, WRIST

_FINGERS = tuple(FINGER_CHAINS)
_TIPS = [chain[-1] for chain in FINGER_CHAINS.values()]
FEATURE_NAMES: tuple[str, ...] = (
    *(f"{finger}_bend_{j}" for finger in _FINGERS for j in range(3)),
    *(f"thumb_tip_to_{finger}_tip" for finger in _FINGERS[1:]),
    *(f"{finger}_tip_to_wrist" for finger in _FINGERS),
    *(f"{finger}_tip_height" for finger in _FINGERS),
    *(f"{a}_tip_to_{b}_tip" for a, b in zip(_FINGERS[1:-1], _FINGERS[2:])),
)


def gate_features(keypoints) -> np.ndarray:
    """Features (N, 32) of keypoints (21, 3) or (N, 21, 3) of right hands (see the module docstring)."""
    array = validate_keypoints(keypoints)
    p = to_palm_frame(array[None] if array.ndim == 2 else array)
    columns = []
    for chain in FINGER_CHAINS.values():
        bones = np.diff(p[:, (WRIST, *chain)], axis=1)
        bones /= np.linalg.norm(bones, axis=-1, keepdims=True)
        columns.append(np.arccos(np.clip(np.sum(bones[:, :-1] * bones[:, 1:], axis=-1), -1.0, 1.0)))
    tips = p[:, _TIPS]
    columns += [np.linalg.norm(tips[:, 1:] - tips[:, :1], axis=-1), np.linalg.norm(tips, axis=-1), tips[:, :, 2],
                np.linalg.norm(np.diff(tips[:, 1:], axis=1), axis=-1)]
    return np.concatenate(columns, axis=1)


def fit_logistic(x: np.ndarray, targets: np.ndarray, weights: np.ndarray, l2: float,
                 iterations: int = 100) -> tuple[np.ndarray, float]:
    """(coefficients (F,), intercept) of the weighted logistic regression of ``targets`` (N,) in [0, 1] on
    ``x`` (N, F), penalised by ``l2`` times the squared coefficients (not the intercept)."""
    x = np.asarray(x, dtype=float)
    design = np.hstack([x, np.ones((len(x), 1))])
    penalty = np.diag(np.r_[np.full(x.shape[1], float(l2)), 1e-9])
    beta = np.zeros(x.shape[1] + 1)
    for _ in range(iterations):
        s = 1.0 / (1.0 + np.exp(-design @ beta))
        gradient = design.T @ (weights * (s - targets)) + penalty @ beta
        hessian = (design * (weights * s * (1.0 - s))[:, None]).T @ design + penalty
        step = np.linalg.solve(hessian, gradient)
        beta -= step
        if np.max(np.abs(step)) < 1e-9:
            break
    return beta[:-1], float(beta[-1])


@dataclass(frozen=True)
class GraspGate:
    """Standardisation (``mean``, ``scale``: (32,)), logistic ``coefficients`` (32,) and ``intercept``, and
    ``threshold`` on the score; ``real_hands``: how many real photos' hands it was fitted on (0: none)."""

    mean: np.ndarray
    scale: np.ndarray
    coefficients: np.ndarray
    intercept: float
    threshold: float = float("-inf")
    real_hands: int = 0

    @classmethod
    def fit(cls, keypoints: np.ndarray, is_grasp: np.ndarray, weights: np.ndarray, l2: float) -> "GraspGate":
        """The gate (threshold -inf: set it with :meth:`with_threshold`) fitted on keypoints (N, 21, 3),
        ``is_grasp`` (N,) bool and per-hand ``weights`` (N,)."""
        x = gate_features(keypoints)
        mean, scale = x.mean(axis=0), x.std(axis=0) + 1e-6
        coefficients, intercept = fit_logistic((x - mean) / scale, np.asarray(is_grasp, dtype=float),
                                               np.asarray(weights, dtype=float), l2)
        return cls(mean, scale, coefficients, intercept)

    def with_threshold(self, threshold: float, real_hands: int | None = None) -> "GraspGate":
        return GraspGate(self.mean, self.scale, self.coefficients, self.intercept, float(threshold),
                         self.real_hands if real_hands is None else int(real_hands))

    def score(self, keypoints) -> np.ndarray:
        """(N,) log-odds that each hand holds a grasp."""
        return (gate_features(keypoints) - self.mean) / self.scale @ self.coefficients + self.intercept

    def uncertain(self, keypoints) -> np.ndarray:
        """(N,) bool: the score is below the threshold."""
        return self.score(keypoints) < self.threshold

    def to_dict(self) -> dict:
        return {"mean": self.mean.tolist(), "scale": self.scale.tolist(), "coefficients": self.coefficients.tolist(),
                "intercept": float(self.intercept), "threshold": float(self.threshold),
                "real_hands": int(self.real_hands)}

    @classmethod
    def from_dict(cls, data: dict) -> "GraspGate":
        return cls(np.array(data["mean"]), np.array(data["scale"]), np.array(data["coefficients"]),
                   float(data["intercept"]), float(data["threshold"]), int(data.get("real_hands", 0)))
