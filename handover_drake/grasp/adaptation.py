"""Tuning a trained grasp MLP on new labelled grasps, without retraining from scratch.

:func:`fine_tune` continues training a copy of the MLP on new grasps (hard labels, or
soft targets such as the uniform distribution for a hand that holds no grasp) mixed
with *replay* grasps of the data it was trained on, so it learns the new ones without
forgetting the others; the input standardisation stays as trained. It tunes the
synthetic model on real photos (``training.real_training``); one person's few grasps
go through ``grasp.person`` instead (fine-tuning on k = 1-5 grasps per topology gained
less on the person and lost more on the others).
"""

from __future__ import annotations

import copy

import numpy as np
import torch

from handover_drake.hand.topologies import TOPOLOGIES


def one_hot(labels: np.ndarray) -> np.ndarray:
    """Targets (N, 6) of topology indices (N,)."""
    targets = np.zeros((len(labels), len(TOPOLOGIES)), dtype=np.float32)
    targets[np.arange(len(labels)), labels] = 1.0
    return targets


def topology_indices(labels) -> np.ndarray:
    """Topology indices (N,) of codes or indices; ValueError naming an unknown one."""
    labels = np.atleast_1d(np.asarray(labels))
    if labels.dtype.kind in "iu":
        bad = labels[(labels < 0) | (labels >= len(TOPOLOGIES))]
        if bad.size:
            raise ValueError(f"topology index {bad[0]} outside 0..{len(TOPOLOGIES) - 1}")
        return labels.astype(np.int64)
    unknown = sorted({str(c) for c in labels} - set(TOPOLOGIES))
    if unknown:
        raise ValueError(f"unknown topology code(s) {unknown}; expected {list(TOPOLOGIES)}")
    return np.array([TOPOLOGIES.index(str(c)) for c in labels], dtype=np.int64)


def fine_tune(model, features: np.ndarray, targets: np.ndarray, replay_features: np.ndarray,
              replay_targets: np.ndarray, *, steps: int = 300, batch_size: int = 64, new_share: float = 0.5,
              learning_rate: float = 3e-4, head_only: bool = False, seed: int = 0):
    """A copy of ``model`` trained ``steps`` Adam steps on soft-target cross-entropy; each batch holds
    ``new_share`` new grasps (drawn with replacement) and the rest replay grasps. ``head_only``: only
    the last two layers (256 -> 32 -> 6) change."""
    if len(features) == 0:
        raise ValueError("no grasps to tune on")
    if len(features) != len(targets) or len(replay_features) != len(replay_targets):
        raise ValueError(f"features and targets differ in length: {len(features)} vs {len(targets)}, "
                         f"replay {len(replay_features)} vs {len(replay_targets)}")
    generator = torch.Generator().manual_seed(seed)
    tuned = copy.deepcopy(model).train()
    optimiser = torch.optim.Adam((tuned.layers[-3:] if head_only else tuned).parameters(), lr=learning_rate)
    x_new, t_new = (torch.as_tensor(np.asarray(a, dtype=np.float32)) for a in (features, targets))
    x_old, t_old = (torch.as_tensor(np.asarray(a, dtype=np.float32)) for a in (replay_features, replay_targets))
    n_new = max(1, round(new_share * batch_size)) if len(x_old) else batch_size
    for _ in range(steps):
        pick = torch.randint(len(x_new), (n_new,), generator=generator)
        x, t = x_new[pick], t_new[pick]
        if len(x_old):
            old = torch.randint(len(x_old), (batch_size - n_new,), generator=generator)
            x, t = torch.cat([x, x_old[old]]), torch.cat([t, t_old[old]])
        optimiser.zero_grad()
        loss = -(t * torch.log_softmax(tuned(x), dim=1)).sum(dim=1).mean()
        loss.backward()
        optimiser.step()
    return tuned.eval()
