"""HandKeypointDetector in the station: world keypoints from rendered images match kinematics."""

import numpy as np
import pytest
from pydrake.common.schema import Rotation
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from handover_drake.hand.receivers import get_receiver
from handover_drake.perception import (
    CameraIntrinsics,
    DetectionStatus,
    GroundTruthHandDetector,
)
from handover_drake.perception.hand_keypoint_detector import (
    STATUS_CODES,
    HandKeypointDetector,
)
from handover_drake.perception.rendered_hand_detector import (
    RenderedHandDetector,
    hand_viewing_camera,
)
from handover_drake.station.builder import MakeHandoverStation
from handover_drake.station.scenario import LoadScenario

SVH = get_receiver("schunk_svh")

# Max error per keypoint: 10 mm, about one finger's capsule radius (8.5-10.5 mm). A fit in a
# wrong local minimum (a finger bent the other way, a swapped finger) is off by more than a
# finger width, so this separates right from wrong fits; a correct fit is ~1 mm (depth and
# pixel quantisation).
MAX_KEYPOINT_ERROR_M = 0.010


def _build(camera_name: str):
    scenario = LoadScenario(scenario_name="with_camera").replace(target_from_keypoints=False)
    X_WHand = scenario.X_WHand.GetDeterministicValue()
    config = hand_viewing_camera(X_WHand, camera_name)
    if camera_name == "away_camera":  # the same camera turned 180 degrees about the vertical: floor, no hand
        X_WB = config.X_PB.GetDeterministicValue()
        turned = RotationMatrix(X_WB.rotation().matrix() @ np.diag([-1.0, 1.0, -1.0]))
        config.X_PB.rotation = Rotation(turned)
    scenario = scenario.replace(cameras={camera_name: config})
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", MakeHandoverStation(scenario))
    color_camera, _ = config.MakeCameras()
    intrinsics = CameraIntrinsics.from_camera_info(color_camera.core().intrinsics())
    detector = builder.AddNamedSystem("detector", HandKeypointDetector(
        RenderedHandDetector(RigidTransform(), warm_start=False), intrinsics, 1.0 / config.fps,
        X_BC=color_camera.core().sensor_pose_in_camera_body(), X_WHand=X_WHand))
    for port, source in (("color_image", "rgb_image"), ("depth_image", "depth_image"), ("X_WB", "X_WB")):
        builder.Connect(station.GetOutputPort(f"{camera_name}.{source}"), detector.GetInputPort(port))
    builder.ExportOutput(detector.GetOutputPort("p_WK"), "p_WK")
    builder.ExportOutput(detector.GetOutputPort("status"), "status")
    builder.ExportOutput(station.GetOutputPort("receiver.keypoints"), "truth")
    diagram = builder.Build()
    return diagram, station


@pytest.fixture(scope="module")
def viewing():
    return _build("hand_camera")


@pytest.mark.parametrize("code, seed", [("wc", 0), ("rp", 1), ("wt", 2)])
def test_world_keypoints_match_kinematics(viewing, code, seed):
    diagram, station = viewing
    context = diagram.CreateDefaultContext()
    plant = station.plant()
    q, _ = SVH.sample_posture(code, np.random.default_rng(seed))
    SVH.set_posture(plant, plant.GetMyMutableContextFromRoot(context),
                       plant.GetModelInstanceByName("schunk_svh_right"), q)
    diagram.ExecuteInitializationEvents(context)
    assert STATUS_CODES[int(diagram.GetOutputPort("status").Eval(context)[0])] == DetectionStatus.OK
    p_WK = diagram.GetOutputPort("p_WK").Eval(context).reshape(21, 3)
    truth = diagram.GetOutputPort("truth").Eval(context).reshape(21, 3)
    assert np.linalg.norm(p_WK - truth, axis=1).max() < MAX_KEYPOINT_ERROR_M


def test_no_hand_in_view_gives_no_hand_and_nan_keypoints():
    diagram, _ = _build("away_camera")
    context = diagram.CreateDefaultContext()
    diagram.ExecuteInitializationEvents(context)
    assert STATUS_CODES[int(diagram.GetOutputPort("status").Eval(context)[0])] == DetectionStatus.NO_HAND
    assert np.all(np.isnan(diagram.GetOutputPort("p_WK").Eval(context)))


def test_works_with_the_ground_truth_backend():
    X_WC = RigidTransform([0.1, 0.2, 0.3])
    p_CK = np.column_stack([np.linspace(-0.05, 0.05, 21), np.zeros(21), np.full(21, 0.5)])  # in view
    truth_W = X_WC.multiply(p_CK.T).T
    intrinsics = CameraIntrinsics.from_fov(32, 24)
    system = HandKeypointDetector(GroundTruthHandDetector(lambda: truth_W, X_WC), intrinsics, 0.1)
    context = system.CreateDefaultContext()
    system.GetInputPort("color_image").FixValue(context, ImageRgba8U(32, 24))
    system.GetInputPort("depth_image").FixValue(context, ImageDepth32F(32, 24))
    system.GetInputPort("X_WB").FixValue(context, X_WC)
    system.ExecuteInitializationEvents(context)
    np.testing.assert_allclose(system.GetOutputPort("p_WK").Eval(context).reshape(21, 3), truth_W, atol=1e-12)


def test_rejects_a_bad_period():
    with pytest.raises(ValueError, match="period_s"):
        HandKeypointDetector(GroundTruthHandDetector(lambda: np.zeros((21, 3))), CameraIntrinsics.from_fov(4, 3), 0.0)


def test_segmenting_by_labels_needs_self_labels_and_a_backend_that_reads_them():
    intrinsics = CameraIntrinsics.from_fov(4, 3)
    with pytest.raises(ValueError, match="hand_labels need self_labels"):
        HandKeypointDetector(GroundTruthHandDetector(lambda: np.zeros((21, 3))), intrinsics, 0.1,
                             self_labels=[1], hand_labels=[2])
    with pytest.raises(ValueError, match="hand_labels need self_labels"):
        HandKeypointDetector(RenderedHandDetector(RigidTransform()), intrinsics, 0.1, hand_labels=[2])
    system = HandKeypointDetector(RenderedHandDetector(RigidTransform()), intrinsics, 0.1, self_labels=[1],
                                  hand_labels=[2])
    assert not system.HasInputPort("color_image") and system.HasInputPort("label_image")
