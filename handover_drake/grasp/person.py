"""One person's way of grasping: topology prototypes in the grasp MLP's last hidden layer.

:class:`PersonPrototypes`, behind ``GraspClassifier.adapt``, trains nothing: it holds
the mean of the person's grasps of each topology in the MLP's last hidden layer (the
training mean where the person gave none) and subtracts ``strength * |h - prototype|^2
/ spread`` from logits / T, so each topology is drawn towards how this person does it.
The network and its calibration stay as they are; the prototypes are a few hundred
numbers saved in the adapted classifier's metadata.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from handover_drake.hand.topologies import TOPOLOGIES

REPLAY_SEED = 7000
ADAPT_STRENGTH = 12.0


@dataclass(frozen=True)
class PersonPrototypes:
    """One person's topology prototypes (6, 32) in the last hidden layer, the hidden layer's mean
    within-topology squared distance ``spread`` and the ``strength`` of the pull."""

    prototypes: np.ndarray
    spread: float
    strength: float = ADAPT_STRENGTH

    def logit_offset(self, hidden: np.ndarray, temperature: float) -> np.ndarray:
        """(N, 6) to add to the logits (so that softmax(logits / T) includes the pull)."""
        d2 = ((np.asarray(hidden)[:, None, :] - self.prototypes[None]) ** 2).sum(axis=-1)
        return -temperature * self.strength * d2 / self.spread

    def to_dict(self) -> dict:
        return {"prototypes": self.prototypes.tolist(), "spread": float(self.spread), "strength": float(self.strength)}

    @classmethod
    def fit(cls, hidden: np.ndarray, labels: np.ndarray, reference_hidden: np.ndarray, reference_labels: np.ndarray,
            strength: float = ADAPT_STRENGTH) -> "PersonPrototypes":
        """From the person's hidden features (N, 32) and topology indices (N,), and those of reference grasps of
        other persons (every topology), which give the spread and the prototypes the person gave no grasp of."""
        if strength < 0:
            raise ValueError(f"strength must be >= 0, got {strength}")
        means = np.stack([reference_hidden[reference_labels == c].mean(axis=0) for c in range(len(TOPOLOGIES))])
        spread = float(((reference_hidden - means[reference_labels]) ** 2).sum(axis=1).mean())
        prototypes = np.stack([hidden[labels == c].mean(axis=0) if np.any(labels == c) else means[c]
                               for c in range(len(TOPOLOGIES))])
        return cls(prototypes, spread, strength)

    @classmethod
    def from_dict(cls, data: dict | None) -> "PersonPrototypes | None":
        return None if not data else cls(np.array(data["prototypes"]), float(data["spread"]), float(data["strength"]))


@lru_cache(maxsize=2)
def replay_grasps(n_per_class: int = 100, seed: int = REPLAY_SEED) -> tuple[np.ndarray, np.ndarray]:
    """Synthetic grasps of other persons (keypoints (N, 21, 3), indices (N,)), as the shipped model saw
    them: half exact, half seen MediaPipe-like."""
    from handover_drake.grasp.training.dataset import make_dataset

    half = max(1, n_per_class // 2)
    exact = make_dataset(half, max(1, half // 5), seed, obs_noise_m=0.002, dropout=0.01)
    observed = make_dataset(half, max(1, half // 5), seed + 1, observe=True)
    return np.concatenate([exact.keypoints, observed.keypoints]), np.concatenate([exact.labels, observed.labels])
