"""The MediaPipe backend (skipped without the [vision] extra); real photos only where ../shared/real_hands exists."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

pytest.importorskip("mediapipe")

from handover_drake.perception.detector import CameraIntrinsics, DetectionStatus  # noqa: E402
from handover_drake.perception.image_io import load_rgb  # noqa: E402
from handover_drake.perception.mediapipe_detector import MediaPipeHandDetector  # noqa: E402

REAL_HANDS = Path(__file__).resolve().parents[1].parent / "shared" / "real_hands"
needs_photos = pytest.mark.skipif(not (REAL_HANDS / "images").is_dir(), reason="no ../shared/real_hands")


@pytest.fixture(scope="module")
def detector():
    with MediaPipeHandDetector() as d:
        yield d


def photo(stem):
    return load_rgb(REAL_HANDS / "images" / f"{stem}.jpg").rgb


def annotation(stem):
    return json.loads((REAL_HANDS / "annotations" / "derived" / f"{stem}.json").read_text())


def drawn_hand():
    """A cartoon hand: a palm and five fingers as skin-coloured shapes on a dark background."""
    image = np.full((256, 256, 3), 40, np.uint8)
    skin = (224, 172, 140)
    cv2.ellipse(image, (128, 170), (45, 55), 0, 0, 360, skin, -1)
    for x, length, angle in [(90, 60, -25), (108, 85, -8), (128, 95, 0), (148, 85, 8), (166, 65, 18)]:
        tip = (int(x + length * np.sin(np.radians(angle))), int(130 - length * np.cos(np.radians(angle))))
        cv2.line(image, (x, 135), tip, skin, 16)
    return image


def test_drawn_and_blank_images_keep_the_contract(detector):
    for image in (drawn_hand(), np.full((200, 300, 3), 127, np.uint8)):
        detection = detector.detect(image)
        assert detection.keypoints_C.shape == (21, 3)
        if not detection.found:
            assert detection.status == DetectionStatus.NO_HAND and "tried: plain" in detection.message
    blank = detector.detect(np.full((200, 300, 3), 127, np.uint8))
    assert blank.status == DetectionStatus.NO_HAND


def test_bad_images_are_a_status_not_an_exception(detector):
    assert detector.detect(np.zeros((0, 0, 3), np.uint8)).status == DetectionStatus.BAD_IMAGE
    assert detector.detect(np.zeros((5, 5, 3), np.uint8)).status == DetectionStatus.BAD_IMAGE
    assert detector.detect(None).status == DetectionStatus.BAD_IMAGE


@needs_photos
def test_right_hand_photo_matches_its_annotation(detector):
    stem = "mmpose_1"  # a right hand (FreiHAND), 224 px, 2D keypoints annotated
    detection = detector.detect(photo(stem))
    assert detection.status == DetectionStatus.OK and detection.handedness == "right"
    error_px = np.linalg.norm(detection.keypoints_px - np.array(annotation(stem)["kp2d_px"]), axis=1)
    assert np.median(error_px) < 15.0
    assert np.all(detection.keypoints_C[:, 2] > 0)
    bone = np.linalg.norm(detection.keypoints_C[9] - detection.keypoints_C[0])
    assert 0.05 < bone < 0.15  # wrist to middle MCP of an adult hand, metres


@needs_photos
def test_retries_find_a_left_hand_in_the_camera_frame(detector):
    stem = "mmpose_6"  # InterHand2.6M left hand that plain MediaPipe misses; 3D in the camera frame annotated
    ann = annotation(stem)
    image = photo(stem)
    intrinsics = CameraIntrinsics.from_matrix(ann["K"], image.shape[1], image.shape[0])
    detection = detector.detect(image, intrinsics=intrinsics)
    assert detection.found and detection.attempt != "plain" and detection.handedness == "left"
    truth = np.array(ann["kp3d_cam_mm"]) / 1000.0
    relative_error = np.linalg.norm((detection.keypoints_C - detection.keypoints_C[0]) - (truth - truth[0]), axis=1)
    assert np.mean(relative_error) < 0.06  # hand shape (wrist-relative) within 6 cm on average


@needs_photos
def test_two_hands_pick_one_and_say_so(detector):
    right = photo("mmpose_1")
    both = np.hstack([right, np.ascontiguousarray(right[:, ::-1])])  # the hand and its mirror image: two hands
    detection = detector.detect(both)
    assert detection.status == DetectionStatus.MULTIPLE_HANDS and detection.found
    assert "2 hands" in detection.message


@needs_photos
def test_depth_sets_the_distance(detector):
    image = photo("mmpose_1")
    depth = np.full(image.shape[:2], 0.7, np.float32)
    detection = detector.detect(image, depth=depth)
    assert abs(np.median(detection.keypoints_C[:, 2]) - 0.7) < 0.03


@needs_photos
def test_recognize_with_mediapipe_on_photos_and_a_bad_file(tmp_path):
    from handover_drake.cli.recognize import main
    from handover_drake.grasp.recognition import RESULT_KEYS

    folder = tmp_path / "photos"
    folder.mkdir()
    for stem in ("mmpose_1", "mmpose_2"):
        (folder / f"{stem}.jpg").write_bytes((REAL_HANDS / "images" / f"{stem}.jpg").read_bytes())
    (folder / "broken.png").write_bytes(b"\x89PNG not really")
    out = tmp_path / "out"
    assert main([str(folder), "--out", str(out), "--no-progress"]) == 0
    results = {p.stem: json.loads(p.read_text()) for p in out.glob("*.json")}
    assert set(results) == {"mmpose_1", "mmpose_2", "broken"}
    assert all(tuple(r) == RESULT_KEYS for r in results.values())
    assert results["mmpose_1"]["found"] and results["mmpose_2"]["found"] and not results["broken"]["found"]
    assert (out / "mmpose_1_annotated.png").is_file()
