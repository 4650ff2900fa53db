"""The hand keypoint detector backends for real photos, by name (``recognize --backend``)."""

from __future__ import annotations

from handover_drake.perception.detector import HandKeypointDetectorBackend

BACKENDS: dict[str, str] = {"mediapipe": "MediaPipe Hands (real photos; needs the [vision] extra)"}


def make_backend(name: str) -> HandKeypointDetectorBackend:
    """The detector backend called ``name`` (see ``BACKENDS``)."""
    if name == "mediapipe":
        from handover_drake.perception.mediapipe_detector import MediaPipeHandDetector

        return MediaPipeHandDetector()
    raise ValueError(f"unknown backend {name!r}; expected one of {sorted(BACKENDS)}")
