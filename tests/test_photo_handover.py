"""The photo's hand poses the receiver as the recognised grasp, and the learned handover goes to it
(synthetic hands only: no photo and no MediaPipe needed)."""

from __future__ import annotations

import numpy as np
import pytest

from handover_drake.grasp.classifier import GraspClassifier
from handover_drake.grasp.training.synthesis import sample_persons, synthesize_grasps
from handover_drake.hand.retarget import PRIOR_LADDER, retarget_to_schunk
from handover_drake.hand.schunk import SCHUNK_LOWER, SCHUNK_UPPER
from handover_drake.hand.schunk_postures import WAITING_POSTURES, template_postures
from handover_drake.hand.topologies import TOPOLOGIES
from handover_drake.trials.outcome import Status
from handover_drake.trials.photo_handover import closed_posture_from, hand_over_to_posed_hand, pose_receiver
from handover_drake.trials.scripted_handover import TrialTiming


@pytest.fixture(scope="module")
def classifier() -> GraspClassifier:
    return GraspClassifier.load_default()


def _hands(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    labels = np.arange(len(TOPOLOGIES))
    return synthesize_grasps(labels, labels, sample_persons(len(labels), rng), rng, obs_noise_m=0.002).keypoints


def test_the_posed_receiver_reads_as_the_recognised_grasp(classifier):
    for hand in _hands(seed=5):
        codes, _, uncertain = classifier.classify(hand[None])
        if uncertain[0]:
            continue
        posed = pose_receiver(hand, str(codes[0]), classifier.classify)
        assert posed.accepted and posed.prior_weight in PRIOR_LADDER
        assert classifier.classify(posed.keypoints[None])[0][0] == codes[0]
        assert np.all(posed.q >= SCHUNK_LOWER) and np.all(posed.q <= SCHUNK_UPPER)
        if posed.prior_weight == 0.0:  # read right as it is: no pull, the free retarget
            np.testing.assert_allclose(posed.q, retarget_to_schunk(hand).q, atol=1e-6)


def test_even_another_grasp_than_the_hands_is_reached(classifier):
    # the strongest pull gives (nearly) the waiting posture, which the classifier reads as its grasp
    hand = _hands(seed=6)[0]
    for topology in ("rp", "wt"):
        posed = pose_receiver(hand, topology, classifier.classify)
        assert posed.accepted and classifier.classify(posed.keypoints[None])[0][0] == topology


def test_the_closed_hand_moves_as_the_template_closes():
    waiting = WAITING_POSTURES["wh"] + 0.05
    closed = closed_posture_from(waiting, "wh")
    template_waiting, template_closed = template_postures("wh")
    expected = np.clip(waiting + template_closed - template_waiting, SCHUNK_LOWER, SCHUNK_UPPER)
    np.testing.assert_allclose(closed, expected)


@pytest.mark.slow
def test_the_learned_handover_to_a_posed_hand_holds():
    from handover_drake.control.clearance_shield import ClearanceShield
    from handover_drake.rl.run_folder import load_shipped_policy

    outcome, meshcat, frame = hand_over_to_posed_hand(
        WAITING_POSTURES["wh"], "wh", load_shipped_policy(), ClearanceShield(margin=0.001),
        TrialTiming(approach=2.0, settle=0.2, close=0.5, hold=1.0))
    assert meshcat is None and frame is None
    assert outcome.recognized_topology == "wh" and outcome.status == Status.SUCCESS
