"""The photos' keypoints cache is keyed by photo: a run on a few photos never clobbers a full cache,
and a cache that lacks photos has them detected and added, never silently used (no ../shared needed)."""

from __future__ import annotations

import argparse
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from handover_drake.grasp import real_photos
from handover_drake.grasp.real_photos import Hand, detect_keypoints, load_labels

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture
def shared(tmp_path):
    """A shared folder of 20 fake labelled photos (empty files: the backend is replaced)."""
    folder = tmp_path / "shared" / "real_grasps"
    folder.mkdir(parents=True)
    records = [{"image": f"p{i:02d}.jpg", "source": f"s{i % 3}", "label": "wp", "alt": None, "confidence": "high",
                "note": ""} for i in range(20)]
    for r in records:
        (folder / r["image"]).touch()
    (folder / "labels.json").write_text(json.dumps(records))
    return tmp_path / "shared"


@pytest.fixture
def detected(monkeypatch):
    """The images each backend call detects, in call order; the fake backend finds a hand per photo, its
    keypoints filled with the photo's number."""
    calls = []

    def fake_backend(records, backend):
        calls.append([r.image for r in records])
        return {r.image: Hand(np.full((21, 3), float(r.image[1:3])), "Right", "full", np.zeros((21, 2)), 0.9,
                              (640, 480)) for r in records}

    monkeypatch.setattr(real_photos, "_run_backend", fake_backend)
    return calls


def cached_images(cache: Path) -> list[str]:
    with np.load(cache) as data:
        return sorted(map(str, data["images"]))


def test_a_tiny_run_reads_the_full_cache_and_leaves_it_whole(shared, detected, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    spec = importlib.util.spec_from_file_location("real_grasps", BENCHMARKS / "real_grasps.py")
    real_grasps = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(real_grasps)
    records = load_labels(shared)
    out = tmp_path / "out"
    full = detect_keypoints(records, out / "keypoints.npz")
    assert detected == [[r.image for r in records]]
    parser = argparse.ArgumentParser()
    real_grasps.add_data_arguments(parser)
    args = parser.parse_args(["--shared", str(shared), "--out", str(out), "--tiny"])
    tiny_records, tiny = real_grasps.load_hands(args)
    assert len(tiny_records) == real_grasps.TINY_PHOTOS < len(records)
    assert len(detected) == 1, "the tiny run detected photos the full cache holds"
    assert cached_images(out / "keypoints.npz") == sorted(r.image for r in records)
    assert list(tiny) == [r.image for r in tiny_records]
    assert all(np.array_equal(tiny[image].keypoints_C, full[image].keypoints_C) for image in tiny)
    assert args.out == out / "tiny"


def test_a_cache_lacking_photos_has_only_those_detected_and_added(shared, detected, tmp_path):
    records = load_labels(shared)
    cache = tmp_path / "keypoints.npz"
    detect_keypoints(records[:5], cache)
    hands = detect_keypoints(records, cache)
    assert detected == [[r.image for r in records[:5]], [r.image for r in records[5:]]]
    assert list(hands) == [r.image for r in records]
    assert cached_images(cache) == sorted(r.image for r in records)
    assert hands["p07.jpg"].keypoints_C[0, 0] == 7.0 and hands["p07.jpg"].image_size == (640, 480)
    detect_keypoints(records, cache)
    assert len(detected) == 2, "a cache holding every photo was detected again"


def test_a_cache_of_another_backend_is_refused_not_overwritten(shared, detected, tmp_path):
    records = load_labels(shared)
    cache = tmp_path / "keypoints.npz"
    detect_keypoints(records, cache, "mediapipe")
    with pytest.raises(ValueError, match="mediapipe backend's keypoints"):
        detect_keypoints(records, cache, "rendered")
    assert cached_images(cache) == sorted(r.image for r in records) and len(detected) == 1
