"""Keypoints of the simulated receiver (the Schunk SVH) in its WAITING postures.

The classifier is trained on human hands but, in the station, looks at the Schunk hand,
whose proportions (a long palm, short coupled fingers, a differently placed thumb) and
whose waiting postures (open pre-shapes that keep 1 cm from the object) differ from any
synthetic human grasp. Our answer to that domain gap is twofold: the ``canonical``
preprocessing removes every proportion (only bone directions in the palm frame are
left), and the shipped model mixes Schunk variants into its training set. Those come
from a different stream of persons (``GraspHabit``) than the evaluation's: training
uses seed ``SCHUNK_TRAIN_SEED``, the benchmark ``SCHUNK_TEST_SEED``, so the reported
Schunk accuracy is on habits never seen in training (the six templates themselves are
necessarily shared: there is one per topology).
"""

from __future__ import annotations

import numpy as np

from handover_drake.grasp.training.synthesis import random_rotations
from handover_drake.hand.human_hand import transform_keypoints
from handover_drake.hand.topologies import TOPOLOGIES

SCHUNK_TRAIN_SEED = 1000
SCHUNK_TEST_SEED = 2000


def schunk_waiting_keypoints(n_per_class: int, seed: int, *, random_wrist: bool = True,
                             kinematics=None) -> tuple[np.ndarray, np.ndarray]:
    """(keypoints (N, 21, 3) metres, labels (N,)): ``n_per_class`` WAITING variants per topology.

    Each variant is a new person (``GraspHabit.sample``) and trial (``sample_posture``);
    with ``random_wrist`` the hand gets a uniform random orientation and a position in a
    1 m cube, as the synthetic human grasps do.
    """
    from handover_drake.hand.schunk import SchunkKinematics
    from handover_drake.hand.schunk_postures import GraspHabit, sample_posture

    kinematics = kinematics or SchunkKinematics()
    rng = np.random.default_rng(seed)
    keypoints, labels = [], []
    for index, code in enumerate(TOPOLOGIES):
        for _ in range(n_per_class):
            waiting, _closed = sample_posture(code, rng, GraspHabit.sample(rng))
            keypoints.append(kinematics.keypoints(waiting))
            labels.append(index)
    keypoints = np.array(keypoints)
    if random_wrist:
        n = len(labels)
        keypoints = transform_keypoints(keypoints, random_rotations(n, rng), rng.uniform(-0.5, 0.5, (n, 3)))
    return keypoints, np.array(labels)
