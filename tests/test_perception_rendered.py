"""RenderedHandDetector's contract on renders of the station's Schunk hand made here."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from handover_drake.hand.receivers import get_receiver
from handover_drake.perception import (
    CameraIntrinsics,
    DetectionStatus,
    HandKeypointDetectorBackend,
)
from handover_drake.perception.rendered_hand_detector import (
    RenderedHandDetector,
    hand_viewing_camera,
)
from handover_drake.station.builder import MakeHandoverStation
from handover_drake.station.scenario import LoadScenario

SVH = get_receiver("schunk_svh")


pytestmark = pytest.mark.slow  # simulation-heavy, training or notebooks

@pytest.fixture(scope="module")
def render():
    """render(q) -> (rgb, depth, intrinsics, X_CH, p_CK truth) for the SVH in posture q."""
    scenario = LoadScenario(scenario_name="with_camera").replace(target_from_keypoints=False)
    X_WHand = scenario.X_WHand.GetDeterministicValue()
    config = hand_viewing_camera(X_WHand)
    station = MakeHandoverStation(scenario.replace(cameras={"hand_camera": config}))
    color_camera, _ = config.MakeCameras()
    intrinsics = CameraIntrinsics.from_camera_info(color_camera.core().intrinsics())
    context = station.CreateDefaultContext()
    plant = station.plant()
    X_WC = config.X_PB.GetDeterministicValue().multiply(color_camera.core().sensor_pose_in_camera_body())

    def _render(q):
        SVH.set_posture(plant, plant.GetMyMutableContextFromRoot(context),
                           plant.GetModelInstanceByName("schunk_svh_right"), q)
        rgb = station.GetOutputPort("hand_camera.rgb_image").Eval(context).data[:, :, :3].copy()
        depth = station.GetOutputPort("hand_camera.depth_image").Eval(context).data[:, :, 0].copy()
        truth_W = station.receiver_keypoints(context)
        return rgb, depth, intrinsics, X_WC.inverse().multiply(X_WHand), X_WC.inverse().multiply(truth_W.T).T

    return _render


def test_is_a_backend_and_fits_two_postures(render):
    detector = RenderedHandDetector(RigidTransform(), warm_start=False)
    assert isinstance(detector, HandKeypointDetectorBackend)
    for code, seed in (("wh", 3), ("rc", 4)):
        rgb, depth, intrinsics, X_CH, truth_C = render(SVH.sample_posture(code, np.random.default_rng(seed))[0])
        detector.X_CH = X_CH
        detection = detector.detect(rgb, depth, intrinsics)
        assert detection.status == DetectionStatus.OK and detection.handedness == "right"
        assert np.linalg.norm(detection.keypoints_C - truth_C, axis=1).max() < 0.010  # see test_hand_keypoint_detector
        assert np.all((detection.confidence > 0.5) & (detection.confidence <= 1.0))
        assert detection.keypoints_px.shape == (21, 2)


def test_warm_start_tracks_a_posture_change(render):
    detector = RenderedHandDetector(RigidTransform())
    q0 = SVH.sample_posture("wp", np.random.default_rng(5))[0]
    for q in (q0, q0 + 0.1):
        rgb, depth, intrinsics, detector.X_CH, truth_C = render(q)
        detection = detector.detect(rgb, depth, intrinsics)
        assert np.linalg.norm(detection.keypoints_C - truth_C, axis=1).max() < 0.010


def test_no_hand_bad_image_and_bad_arguments(render):
    rgb, depth, intrinsics, X_CH, _ = render(np.zeros(9))
    detector = RenderedHandDetector(X_CH)
    grey = np.full_like(rgb, 128)
    assert detector.detect(grey, depth, intrinsics).status == DetectionStatus.NO_HAND  # no skin pixels
    detector.X_CH = RigidTransform([0.0, 0.0, 5.0]).multiply(X_CH)  # the hand base is not where the skin is
    assert detector.detect(rgb, depth, intrinsics).status == DetectionStatus.NO_HAND
    assert detector.detect(rgb, None, intrinsics).status == DetectionStatus.BAD_IMAGE
    assert detector.detect(rgb, depth[:10], intrinsics).status == DetectionStatus.BAD_IMAGE
    with pytest.raises(ValueError, match="iterations"):
        RenderedHandDetector(X_CH, iterations=0)


def test_the_fits_jacobian_matches_central_differences(render):
    """The residual's analytic Jacobian (joints and, tracking, the base offset) against central
    differences of the residual, off the optimum (a perturbed posture, a moved base)."""
    import cv2

    q = SVH.sample_posture("wp", np.random.default_rng(5))[0]
    rgb, depth, intrinsics, X_CH, _ = render(q)
    detector = RenderedHandDetector(X_CH, track_position=True)
    mask = detector.near_hand(detector.skin_pixels(rgb), depth, intrinsics)
    rows, columns = np.nonzero(mask)
    p_H = X_CH.inverse().multiply(detector._back_project(depth[rows, columns], rows, columns, intrinsics)[:300].T).T
    free = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 3).astype(float)
    rng = np.random.default_rng(0)
    x = np.append(np.clip(q + rng.normal(0.0, 0.1, 9), SVH.lower, SVH.upper), rng.normal(0.0, 0.004, 3))
    residual = lambda x: detector._residual(x[:9], p_H, free, depth, intrinsics, x[9:])  # noqa: E731
    r, J = detector._residual(x[:9], p_H, free, depth, intrinsics, x[9:], jacobian=True)
    steps = 1e-6 * np.eye(len(x))
    J_differences = np.column_stack([(residual(x + step) - residual(x - step)) / 2e-6 for step in steps])
    assert np.array_equal(r, residual(x)) and np.abs(J).max() > 0.1
    np.testing.assert_allclose(J, J_differences, atol=1e-4)
