"""Calibrated probabilities and the "uncertain" answer of the grasp classifier.

Three tests decide that a hand is uncertain (each off until fitted):

- the top probability, after temperature scaling (softmax(logits / T)), is below
  ``threshold``;
- the hand is unlike every topology: the Mahalanobis distance of the MLP's last hidden
  layer (32 units) to the nearest topology's mean (one covariance shared by the
  topologies, fitted on training data) is above ``distance_threshold``;
- the grasp gate (``grasp.gate.GraspGate``, on the keypoints themselves) scores it below
  its threshold: the hand holds no grasp.

``fit_temperature``, ``choose_threshold`` and ``FeatureDistance.fit`` derive them from
validation data (held-out logits and labels); :class:`Calibration` holds them and is
saved in the classifier's metadata as plain lists and floats.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from handover_drake.grasp.gate import GraspGate

NUM_TOPOLOGIES = 6
TEMPERATURE_GRID = np.exp(np.linspace(np.log(0.05), np.log(50.0), 400))


def softmax(logits: np.ndarray, temperature: float = 1.0) -> np.ndarray:
    """Row-wise softmax of logits (N, 6) / temperature."""
    z = np.asarray(logits, dtype=float) / temperature
    z = z - z.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


def fit_temperature(logits: np.ndarray, labels: np.ndarray) -> float:
    """The temperature T minimising the negative log-likelihood of ``labels`` (N,) under softmax(logits / T)."""
    logits = np.asarray(logits, dtype=float)
    labels = np.asarray(labels, dtype=int)
    if logits.ndim != 2 or logits.shape[0] != labels.shape[0] or logits.shape[0] == 0:
        raise ValueError(f"need logits (N, K) and labels (N,) with N > 0, got {logits.shape} and {labels.shape}")
    rows = np.arange(labels.size)
    nll = [-np.mean(np.log(softmax(logits, t)[rows, labels] + 1e-12)) for t in TEMPERATURE_GRID]
    return float(TEMPERATURE_GRID[int(np.argmin(nll))])


def choose_threshold(top_p_grasp: np.ndarray, max_uncertain: float = 0.10) -> float:
    """The highest top-probability threshold that calls at most ``max_uncertain`` of the validation
    grasps (their calibrated top probabilities) uncertain."""
    top = np.sort(np.asarray(top_p_grasp, dtype=float))
    if top.size == 0:
        raise ValueError("no validation grasps to choose a threshold on")
    if not 0.0 <= max_uncertain < 1.0:
        raise ValueError(f"max_uncertain must be in [0, 1), got {max_uncertain}")
    allowed = int(np.floor(max_uncertain * top.size))  # this many may fall below the threshold
    return float(top[allowed])


@dataclass(frozen=True)
class FeatureDistance:
    """Mahalanobis distance of hidden features (N, D) to the nearest of the class means (K, D),
    with one shared precision matrix (D, D)."""

    means: np.ndarray
    precision: np.ndarray

    @classmethod
    def fit(cls, hidden: np.ndarray, labels: np.ndarray, ridge: float = 1e-3) -> "FeatureDistance":
        hidden = np.asarray(hidden, dtype=float)
        labels = np.asarray(labels, dtype=int)
        present = np.unique(labels)
        if present.size != NUM_TOPOLOGIES:
            raise ValueError(f"need training features of all {NUM_TOPOLOGIES} topologies, got {present.tolist()}")
        means = np.stack([hidden[labels == k].mean(axis=0) for k in range(NUM_TOPOLOGIES)])
        centred = hidden - means[labels]
        covariance = centred.T @ centred / max(len(hidden) - NUM_TOPOLOGIES, 1)
        covariance += ridge * np.trace(covariance) / covariance.shape[0] * np.eye(covariance.shape[0])
        return cls(means, np.linalg.inv(covariance))

    def __call__(self, hidden: np.ndarray) -> np.ndarray:
        """(N,) distance to the nearest class mean."""
        d = np.asarray(hidden, dtype=float)[:, None, :] - self.means[None]
        return np.sqrt(((d @ self.precision) * d).sum(axis=-1).min(axis=1))


@dataclass(frozen=True)
class Calibration:
    """Temperature, top-probability threshold, the distance test and the grasp gate (None: no such test)."""

    temperature: float = 1.0
    threshold: float = 0.0
    distance: FeatureDistance | None = None
    distance_threshold: float = float("inf")
    gate: GraspGate | None = None

    def __post_init__(self):
        if not self.temperature > 0.0:
            raise ValueError(f"temperature must be > 0, got {self.temperature}")
        if not 0.0 <= self.threshold <= 1.0:
            raise ValueError(f"threshold must be in [0, 1], got {self.threshold}")

    def probabilities(self, logits: np.ndarray) -> np.ndarray:
        return softmax(logits, self.temperature)

    def uncertain(self, probabilities: np.ndarray, hidden: np.ndarray, keypoints=None) -> np.ndarray:
        """(N,) bool: top probability below the threshold, too far from every topology, or (with a gate,
        which needs the ``keypoints`` (N, 21, 3)) no grasp."""
        out = np.asarray(probabilities).max(axis=1) < self.threshold
        if self.distance is not None:
            out = out | (self.distance(hidden) > self.distance_threshold)
        if self.gate is not None:
            if keypoints is None:
                raise ValueError("this calibration has a grasp gate: uncertain() needs the keypoints")
            out = out | self.gate.uncertain(keypoints)
        return out

    def with_gate(self, gate: GraspGate | None, threshold: float | None = None,
                  distance_threshold: float | None = None) -> "Calibration":
        """This calibration with ``gate`` (and, where given, new probability and distance thresholds)."""
        changes = {"threshold": threshold, "distance_threshold": distance_threshold}
        return replace(self, gate=gate, **{k: v for k, v in changes.items() if v is not None})

    def to_dict(self) -> dict:
        out = {"temperature": float(self.temperature), "threshold": float(self.threshold),
               "distance_threshold": float(self.distance_threshold)}
        if self.distance is not None:
            out.update(distance_means=self.distance.means.tolist(), distance_precision=self.distance.precision.tolist())
        if self.gate is not None:
            out["gate"] = self.gate.to_dict()
        return out

    @classmethod
    def from_dict(cls, data: dict | None) -> "Calibration":
        if not data:
            return cls()
        distance = (FeatureDistance(np.array(data["distance_means"]), np.array(data["distance_precision"]))
                    if "distance_means" in data else None)
        gate = GraspGate.from_dict(data["gate"]) if "gate" in data else None
        return cls(float(data["temperature"]), float(data["threshold"]), distance,
                   float(data.get("distance_threshold", float("inf"))), gate)
