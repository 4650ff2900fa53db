"""Calibration and the "uncertain" answer: temperature, threshold, distance test, classify, the LeafSystem port."""

import numpy as np
import pytest
import torch
from pydrake.systems.analysis import Simulator

from handover_drake.grasp import TOPOLOGIES
from handover_drake.grasp.calibration import (
    Calibration,
    FeatureDistance,
    choose_threshold,
    fit_temperature,
    softmax,
)
from handover_drake.grasp.classifier import GraspClassifier
from handover_drake.grasp.grasp_topology_classifier import GraspTopologyClassifier
from handover_drake.grasp.training.dataset import make_dataset
from handover_drake.grasp.training.gestures import GESTURES, synthesize_gestures


def test_temperature_undoes_overconfidence():
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 6, 2000)
    true_logits = rng.normal(0.0, 1.0, (2000, 6))
    true_logits[np.arange(2000), labels] += 1.5
    sampled = np.array([rng.choice(6, p=p) for p in softmax(true_logits)])  # labels drawn from softmax(z)
    assert fit_temperature(5.0 * true_logits, sampled) == pytest.approx(5.0, rel=0.15)
    with pytest.raises(ValueError, match="logits"):
        fit_temperature(np.zeros((0, 6)), np.zeros(0))


def test_threshold_keeps_the_allowed_share_of_grasps_answered():
    top = np.linspace(0.2, 1.0, 100)
    t = choose_threshold(top, 0.10)
    assert np.mean(top < t) == pytest.approx(0.10)
    assert choose_threshold(top, 0.0) == pytest.approx(0.2)
    with pytest.raises(ValueError, match="no validation"):
        choose_threshold([], 0.1)


def test_distance_to_the_nearest_topology():
    rng = np.random.default_rng(1)
    labels = np.repeat(np.arange(6), 50)
    means = 10.0 * np.eye(6, 32)
    hidden = means[labels] + rng.normal(size=(300, 32))
    distance = FeatureDistance.fit(hidden, labels)
    assert np.median(distance(hidden)) < 7.0  # ~sqrt(32) for in-distribution points
    assert distance(np.full((1, 32), 30.0))[0] > 50.0
    with pytest.raises(ValueError, match="all 6"):
        FeatureDistance.fit(hidden[:100], labels[:100])


def test_calibration_round_trip_and_bad_values():
    distance = FeatureDistance(np.zeros((6, 32)), np.eye(32))
    c = Calibration(2.0, 0.4, distance, 9.0)
    back = Calibration.from_dict(c.to_dict())
    assert back.temperature == 2.0 and back.threshold == 0.4 and back.distance_threshold == 9.0
    assert np.array_equal(back.distance.precision, np.eye(32))
    assert Calibration.from_dict(None) == Calibration()
    with pytest.raises(ValueError, match="temperature"):
        Calibration(0.0)
    with pytest.raises(ValueError, match="threshold"):
        Calibration(1.0, 1.5)


@pytest.fixture(scope="module")
def shipped():
    torch.set_num_threads(1)
    return GraspClassifier.load_default()


def test_shipped_model_is_calibrated_and_classify_agrees_with_predict(shipped, tmp_path):
    calibration = shipped.calibration
    assert calibration.temperature > 0 and (0 < calibration.threshold < 1 or calibration.gate is not None)
    keypoints = make_dataset(10, 2, seed=11).keypoints
    codes, probabilities, uncertain = shipped.classify(keypoints)
    labels, p = shipped.predict(keypoints)
    assert np.allclose(probabilities, p) and np.allclose(probabilities.sum(axis=1), 1.0)
    assert all(code is None for code in codes[uncertain])
    assert list(codes[~uncertain]) == list(labels[~uncertain])
    assert np.mean(uncertain) < 0.2
    again = GraspClassifier.load(shipped.save(tmp_path / "m.pt"))
    assert np.allclose(again.classify(keypoints)[1], probabilities)


def test_gestures_are_called_uncertain(shipped):
    assert len(GESTURES) == 6
    gestures = synthesize_gestures(60, np.random.default_rng(5))
    _, probabilities, uncertain = shipped.classify(gestures)
    assert np.mean(uncertain) > 0.8
    assert probabilities.max(axis=1).mean() < 0.5


def test_never_uncertain_without_calibration(shipped):
    plain = shipped.with_calibration(Calibration())
    assert not plain.classify(synthesize_gestures(12, np.random.default_rng(0)))[2].any()


def test_leaf_system_uncertain_port(shipped):
    system = GraspTopologyClassifier(shipped)
    context = system.CreateDefaultContext()
    assert system.GetOutputPort("uncertain").Eval(context)[0] == 1.0  # no hand seen yet
    for keypoints in (make_dataset(1, 1, seed=3).keypoints[0], synthesize_gestures(1, np.random.default_rng(2))[0]):
        system.GetInputPort("keypoints").FixValue(context, keypoints.ravel())
        simulator = Simulator(system, context)
        simulator.Initialize()
        c = simulator.get_context()
        _, probabilities, uncertain = shipped.classify(keypoints)
        assert system.GetOutputPort("uncertain").Eval(c)[0] == float(uncertain[0])
        assert np.allclose(system.GetOutputPort("probabilities").Eval(c), probabilities[0])
        assert TOPOLOGIES[int(system.GetOutputPort("topology").Eval(c)[0])] == TOPOLOGIES[probabilities[0].argmax()]
        context = system.CreateDefaultContext()
