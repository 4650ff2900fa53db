"""Labelled real photos of grasping hands (``../shared/real_grasps``) and a keypoint backend's keypoints on them.

``load_labels`` reads ``labels.json`` (``image``, ``source``, ``label`` among the six
topologies and ``none``, ``alt``, ``confidence``, ``note``); ``detect_keypoints`` gives
a keypoint backend's hand (``perception.backends``; MediaPipe by default) on each photo
through the recogniser's own path (``grasp.recognition.recognize_image``, 60° field of
view), cached in an .npz keyed by image: only photos the cache lacks are detected (and
added to it), so MediaPipe (the ``[vision]`` extra) is needed only then. The photos stay
outside the repository (their licences); nothing in the package needs them to install,
run or be tested.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from handover_drake.files import write_atomic_with
from handover_drake.hand.topologies import TOPOLOGIES
from handover_drake.perception.backends import DEFAULT_PHOTO_BACKEND

LABELS = (*TOPOLOGIES, "none")
SURE = ("medium", "high")
VISION_HINT = ('pip install -e ".[vision]" in a venv of its own, as the README says: python3 -m venv .venv-vision '
               '&& .venv-vision/bin/pip install torch==2.13.0 && .venv-vision/bin/pip install -e ".[vision]"; '
               'then run this with .venv-vision/bin/python')


class SetupError(RuntimeError):
    """The shared photos, their labels or MediaPipe are missing; the message says what to do."""


@dataclass(frozen=True)
class GraspPhoto:
    """One labelled photo: ``image`` as in labels.json (the key everywhere), its file, and the labels."""

    image: str
    path: Path
    source: str
    label: str
    alt: str | None
    confidence: str
    note: str


@dataclass(frozen=True)
class Hand:
    """MediaPipe's result on one photo: camera-frame keypoints (21, 3) or None, handedness, the attempt,
    the landmarks' pixels (21, 2), MediaPipe's handedness score and the image's (width, height)."""

    keypoints_C: np.ndarray | None
    handedness: str | None = None
    attempt: str | None = None
    pixels: np.ndarray | None = None
    score: float | None = None
    image_size: tuple[int, int] | None = None

    @property
    def found(self) -> bool:
        return self.keypoints_C is not None

    def right_hand(self) -> np.ndarray:
        """The keypoints as the classifier's right hand (left hands mirrored)."""
        from handover_drake.perception.lifting import mirror_to_right_hand

        return mirror_to_right_hand(self.keypoints_C, self.handedness)


def load_labels(shared: Path) -> list[GraspPhoto]:
    """The records of ``shared/real_grasps/labels.json`` (``shared`` may also be the real_grasps folder itself);
    SetupError when the folder, labels or photos are missing."""
    folder = Path(shared) if (Path(shared) / "labels.json").is_file() else Path(shared) / "real_grasps"
    labels_file = folder / "labels.json"
    if not labels_file.is_file():
        raise SetupError(f"no labelled real photos: {labels_file} is missing (the shared folder is not in this "
                         f"checkout; give the folder that holds real_grasps/)")
    records = [GraspPhoto(r["image"], (folder / r["image"]).resolve(), r["source"], r["label"], r["alt"],
                          r["confidence"], r["note"]) for r in json.loads(labels_file.read_text())]
    unknown = sorted({r.label for r in records} - set(LABELS))
    missing = [r.image for r in records if not r.path.is_file()]
    if unknown or missing or not records:
        raise SetupError(f"{labels_file}: {len(records)} records, unknown labels {unknown}, "
                         f"missing photos {missing[:5]}{' ...' if len(missing) > 5 else ''}")
    return records


def detect_keypoints(records: list[GraspPhoto], cache: Path | None,
                     backend: str = DEFAULT_PHOTO_BACKEND) -> dict[str, Hand]:
    """The keypoint ``backend``'s hand (``perception.backends``) on every photo, by ``image`` in ``records``' order.

    ``cache`` (an .npz keyed by image) is read for the photos it holds and only the others are detected
    (SetupError without the backend) and added to it: the cache never loses a photo, so a run on a few photos
    neither clobbers a full cache nor is served one that lacks its photos. ValueError when ``cache`` holds
    another backend's keypoints (a cache without a backend name is MediaPipe's) or is not such a cache."""
    cached = _read_cache(Path(cache), backend) if cache is not None and Path(cache).is_file() else {}
    missing = [r for r in records if r.image not in cached]
    if missing:
        cached.update(_run_backend(missing, backend))
        if cache is not None:
            _write_cache(Path(cache), cached, backend)
    return {r.image: cached[r.image] for r in records}


_CACHE_KEYS = {"images", "keypoints", "handedness", "attempt", "pixels", "score", "image_size"}


def _read_cache(cache: Path, backend: str) -> dict[str, Hand]:
    """The hands ``cache`` holds, by image; ValueError unless it is a keypoints cache of ``backend``."""
    with np.load(cache) as data:
        cached_backend = str(data["backend"]) if "backend" in data.files else "mediapipe"
        if not _CACHE_KEYS <= set(data.files):
            raise ValueError(f"{cache} is not a keypoints cache (it lacks {sorted(_CACHE_KEYS - set(data.files))}); "
                             f"remove it or name another cache file")
        if cached_backend != backend:
            raise ValueError(f"{cache} holds the {cached_backend} backend's keypoints, not {backend}'s; name another "
                             f"cache file for {backend}")
        return {str(image): Hand(None if np.isnan(kp).any() else kp, str(side) or None, str(attempt) or None,
                                 None if np.isnan(px).any() else px, None if np.isnan(sc) else float(sc),
                                 tuple(map(int, size)))
                for image, kp, side, attempt, px, sc, size in zip(
                    data["images"], data["keypoints"], data["handedness"], data["attempt"], data["pixels"],
                    data["score"], data["image_size"])}


def _write_cache(cache: Path, hands: dict[str, Hand], backend: str) -> None:
    """``hands`` (by image) written atomically to ``cache``, which :func:`_read_cache` reads back."""
    nan = lambda shape: np.full(shape, np.nan)  # noqa: E731
    write_atomic_with(cache, lambda tmp: np.savez_compressed(
        tmp, images=np.array(list(hands)),
        keypoints=np.array([h.keypoints_C if h.found else nan((21, 3)) for h in hands.values()]),
        handedness=np.array([h.handedness or "" for h in hands.values()]),
        attempt=np.array([h.attempt or "" for h in hands.values()]),
        pixels=np.array([h.pixels if h.pixels is not None else nan((21, 2)) for h in hands.values()]),
        score=np.array([np.nan if h.score is None else h.score for h in hands.values()]),
        image_size=np.array([h.image_size or (0, 0) for h in hands.values()]), backend=np.array(backend)))


def _run_backend(records: list[GraspPhoto], backend: str) -> dict[str, Hand]:
    try:
        from handover_drake.grasp.recognition import recognize_image
        from handover_drake.perception.backends import make_backend

        detector = make_backend(backend)
    except ImportError as exc:
        raise SetupError(f"the keypoints cache does not hold these photos and the {backend} backend is not "
                         f"installed in {sys.executable} ({exc})\n  {VISION_HINT}") from None
    from tqdm import tqdm

    hands = {}
    with detector:
        for record in tqdm(records, desc=backend, unit="photo"):
            report, _ = recognize_image(record.path, detector, grasp=None)
            result, detection = report.result, report.detection
            hands[record.image] = (Hand(np.array(result["keypoints_camera"]), result["handedness"], report.attempt,
                                        detection.keypoints_px, detection.extras.get("handedness_score"),
                                        report.image_size)
                                   if result["found"] else Hand(None))
    return hands
