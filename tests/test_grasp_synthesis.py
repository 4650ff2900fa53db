"""The grasp synthesiser and data sets: seeded, persons differ, fast, round trip through .npz."""

import time

import numpy as np
import pytest

from handover_drake.grasp import TOPOLOGIES
from handover_drake.grasp.preprocessing import palm_size, preprocess
from handover_drake.grasp.training.dataset import (
    load_dataset,
    make_dataset,
    save_dataset,
)
from handover_drake.grasp.training.dataset import main as dataset_main
from handover_drake.grasp.training.synthesis import (
    random_rotations,
    sample_persons,
    synthesize_grasps,
)


def test_same_seed_same_data_other_seed_other_data():
    a, b, c = make_dataset(5, 3, seed=7), make_dataset(5, 3, seed=7), make_dataset(5, 3, seed=8)
    assert np.array_equal(a.keypoints, b.keypoints) and np.array_equal(a.object_sizes_m, b.object_sizes_m)
    assert not np.allclose(a.keypoints, c.keypoints)


def test_paper_size_is_balanced_over_topologies_and_persons():
    d = make_dataset()
    assert len(d) == 600
    assert np.array_equal(np.bincount(d.labels), [100] * len(TOPOLOGIES))
    assert np.array_equal(np.bincount(d.person_ids), [60] * 10)


def test_persons_differ_measurably():
    rng = np.random.default_rng(0)
    persons = sample_persons(2, rng)
    assert np.all((persons.hand_scale >= 0.85) & (persons.hand_scale <= 1.15))
    labels = np.repeat(np.arange(6), 200)
    a = synthesize_grasps(labels, np.zeros_like(labels), persons, rng, random_wrist=False)
    b = synthesize_grasps(labels, np.ones_like(labels), persons, rng, random_wrist=False)
    size_a, size_b = palm_size(a.keypoints), palm_size(b.keypoints)
    ratio = persons.hand_scale[0] / persons.hand_scale[1]
    assert np.isclose(np.median(size_a) / np.median(size_b), ratio, rtol=0.05)
    # Same topology, different person: the mean normalised pose differs beyond trial noise.
    fa, fb = preprocess(a.keypoints, "palm_frame"), preprocess(b.keypoints, "palm_frame")
    for c in range(6):
        gap = np.linalg.norm(fa[labels == c].mean(0) - fb[labels == c].mean(0))
        standard_error = np.sqrt(fa[labels == c].var(0).sum() / 200)
        assert gap > 3 * standard_error


def test_wrist_pose_is_random_and_rotations_are_proper():
    R = random_rotations(100, np.random.default_rng(1))
    assert np.allclose(R @ R.transpose(0, 2, 1), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)
    d = make_dataset(20, 2, seed=0)
    wrists = d.keypoints[:, 0]
    assert wrists.std(axis=0).min() > 0.1


def test_wh_and_rc_overlap():
    """The nearest neighbour (palm frame) of some wh grasps is an rc grasp and vice versa."""
    d = make_dataset(150, 30, seed=3)
    f = preprocess(d.keypoints, "canonical")
    wh, rc = TOPOLOGIES.index("wh"), TOPOLOGIES.index("rc")
    sel = np.flatnonzero(np.isin(d.labels, [wh, rc]))
    dist = np.linalg.norm(f[sel, None] - f[None, sel], axis=-1)
    np.fill_diagonal(dist, np.inf)
    neighbour = d.labels[sel][dist.argmin(axis=1)]
    mixed = np.mean(neighbour != d.labels[sel])
    assert 0.01 < mixed < 0.5


def test_hundred_thousand_poses_well_under_a_minute():
    start = time.perf_counter()
    d = make_dataset(16667, 100, seed=0)
    assert len(d) >= 100_000
    assert time.perf_counter() - start < 30.0


def test_observation_noise_and_dropout_perturb_keypoints():
    clean = make_dataset(10, 2, seed=5)
    noisy = make_dataset(10, 2, seed=5, obs_noise_m=0.003, dropout=0.1)
    error = np.linalg.norm(noisy.keypoints - clean.keypoints, axis=-1)
    assert 0.002 < np.median(error) < 0.01


def test_cli_round_trip(tmp_path):
    out = tmp_path / "g.npz"
    dataset_main(["--out", str(out), "--n-per-class", "4", "--persons", "2", "--seed", "3"])
    loaded = load_dataset(out)
    assert np.array_equal(loaded.keypoints, make_dataset(4, 2, seed=3).keypoints)
    assert loaded.seed == 3
    save_dataset(loaded, tmp_path / "copy.npz")
    assert np.array_equal(load_dataset(tmp_path / "copy.npz").labels, loaded.labels)


def test_bad_dataset_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.npz"):
        load_dataset(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="junk.npz"):
        load_dataset(junk)
