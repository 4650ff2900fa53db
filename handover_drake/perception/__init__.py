"""Hand keypoint detectors: MediaPipe (real photos, optional extra), ground truth (kinematics), the interface.

The MediaPipe backend lives in ``perception.mediapipe_detector`` and is not imported
here, so that this package works without the ``[vision]`` extra.
"""

from handover_drake.perception.detector import (
    CameraIntrinsics,
    DetectionStatus,
    HandDetection,
    HandKeypointDetectorBackend,
)
from handover_drake.perception.ground_truth import (
    GroundTruthHandDetector,
    KeypointNoise,
)
from handover_drake.perception.image_io import (
    BadImageError,
    RgbImage,
    load_rgb,
    to_rgb8,
)
from handover_drake.perception.lifting import lift_to_camera, mirror_to_right_hand

__all__ = [
    "BadImageError", "CameraIntrinsics", "DetectionStatus", "GroundTruthHandDetector", "HandDetection",
    "HandKeypointDetectorBackend", "KeypointNoise", "RgbImage", "lift_to_camera", "load_rgb",
    "mirror_to_right_hand", "to_rgb8",
]
