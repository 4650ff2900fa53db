"""The camera in the loop: the station's camera watches the receiver's hand at its frame rate.

With ``Scenario.camera_loop.enabled`` the station wires, each frame of the camera
``keypoints_camera`` (a periodic discrete update at the camera's ``fps``, at least
``MIN_LOOP_FPS``):

    RgbdSensor (depth and label images only) -> HandKeypointDetector (the hand's pixels found by
    their render labels, the robot's own labels telling when it hides the hand; the backend fits
    the hand's base position too: the hand moves) -> GraspTopologyClassifier -> TopologyEvidence (the topology changes only after
    ``topology_frames`` frames of evidence) -> ObjectPoseEstimator (eq. 1 and the refinement)
    -> TargetPoseFilter (``perception.target_filter``: constant velocity, predicting through
    frames the robot hides or the fit doubts; with ``filter.near_robot_gate`` measuring a frame
    near the robot that agrees with its prediction)

Each stage updates ``STAGE_DELAY`` s after the one before it, so that one frame runs through
the chain within a millisecond of being taken. The filtered pose is the station's
``target.X_WT``, read by the policy's observation and the twist command; the clearance shield
queries the hand's geometry where it is.
"""


import dataclasses
from dataclasses import dataclass, field

from pydrake.systems.framework import DiagramBuilder

from handover_drake.perception.hand_keypoint_detector import ROBOT_MARGIN_PX
from handover_drake.perception.target_filter import TargetFilterConfig

MIN_LOOP_FPS = 10.0  # frames per second the camera in the loop needs at least
STAGE_DELAY = 1e-4  # s between a frame's stages (detector, classifier, topology evidence, filter)


@dataclass
class CameraLoop:
    """The camera-in-the-loop settings (module docstring): ``enabled``; ``topology_frames``:
    the frames in a row of evidence for another topology before the estimate changes to it;
    ``robot_margin_px``: a frame in which a keypoint lies this near the robot's pixels is no
    measurement (``HandKeypointDetector``; None: such frames count, the fit's own share of the
    hand hidden lowering their confidence);
    ``filter``: the target filter's noise model and gates (its ``min_confidence`` also decides
    which frames count as topology evidence)."""

    enabled: bool = False
    topology_frames: int = 3
    robot_margin_px: int | None = ROBOT_MARGIN_PX
    filter: TargetFilterConfig = field(default_factory=TargetFilterConfig)

    def validate(self, scenario) -> "CameraLoop":
        """Raises ValueError naming what does not fit the ``scenario``; returns self."""
        if not self.enabled:
            return self
        if self.robot_margin_px is not None and self.robot_margin_px < 0:
            raise ValueError(f"scenario: camera_loop.robot_margin_px must be >= 0 or null, got {self.robot_margin_px}")
        if self.topology_frames < 1:
            raise ValueError(f"scenario: camera_loop.topology_frames must be >= 1, got {self.topology_frames}")
        try:
            self.filter.validate()
        except ValueError as error:
            raise ValueError(f"scenario: camera_loop.{error}") from None
        if not scenario.keypoints_camera or not scenario.target_from_keypoints:
            raise ValueError("scenario: camera_loop needs keypoints_camera (the camera it watches with) and "
                             "target_from_keypoints: true")
        fps = scenario.cameras[scenario.keypoints_camera].fps
        if fps < MIN_LOOP_FPS:
            raise ValueError(f"scenario: camera_loop needs the camera {scenario.keypoints_camera!r} at "
                             f">= {MIN_LOOP_FPS:g} frames per second, got fps {fps:g}")
        return self


def add_camera_loop(builder: DiagramBuilder, scenario, station_plant, sensor, camera_config):
    """The chain of the module docstring on ``sensor`` (an RgbdSensor in ``builder``, its
    ``camera_config``) in the station's plant (``station_plant``, a ``builder.HandoverPlant``); exports
    ``camera_keypoints.p_WK/status/confidence``, ``grasp.topology/uncertain`` (the persistent
    estimate), ``grasp.frame_topology/probabilities`` (the frame's), ``target.X_WT_measured``,
    ``target.velocity``, ``target.uncertainty``, ``target.occluded``; returns the filtered
    X_WT output port."""
    from handover_drake.grasp.grasp_topology_classifier import GraspTopologyClassifier
    from handover_drake.grasp.models import load_grasp_classifier
    from handover_drake.grasp.object_pose_estimator import ObjectPoseEstimator
    from handover_drake.grasp.topology_evidence import TopologyEvidence
    from handover_drake.perception.backends import backend_entry, make_backend
    from handover_drake.perception.detector import CameraIntrinsics
    from handover_drake.perception.hand_keypoint_detector import HandKeypointDetector
    from handover_drake.perception.target_filter import TargetPoseFilter

    loop = scenario.camera_loop
    period = 1.0 / camera_config.fps
    color_camera, _ = camera_config.MakeCameras()
    X_BC = color_camera.core().sensor_pose_in_camera_body()
    X_WHand = scenario.X_WHand.GetDeterministicValue()
    X_WC = camera_config.X_PB.GetDeterministicValue() @ X_BC
    config = backend_entry(scenario.keypoints_detector).config_type()
    if any(f.name == "track_position" for f in dataclasses.fields(config)):
        config = dataclasses.replace(config, track_position=True)
    backend = make_backend(scenario.keypoints_detector, config, X_CH=X_WC.inverse() @ X_WHand,
                           receiver=scenario.receiver)
    plant = station_plant.plant
    labels = lambda *models: [int(body) for model in models for body in plant.GetBodyIndices(model)]  # noqa: E731
    # MultibodyPlant labels a body's geometry by its index
    detector = builder.AddNamedSystem("hand_keypoint_detector", HandKeypointDetector(
        backend, CameraIntrinsics.from_camera_info(color_camera.core().intrinsics()), period, X_BC=X_BC,
        X_WHand=X_WHand, self_labels=labels(station_plant.sawyer, station_plant.ar10, station_plant.object),
        hand_labels=labels(station_plant.receiver), robot_margin_px=loop.robot_margin_px))
    builder.Connect(sensor.label_image_output_port(), detector.GetInputPort("label_image"))
    builder.Connect(sensor.depth_image_32F_output_port(), detector.GetInputPort("depth_image"))
    builder.Connect(sensor.body_pose_in_world_output_port(), detector.GetInputPort("X_WB"))
    classifier = builder.AddNamedSystem("grasp_classifier", GraspTopologyClassifier(
        load_grasp_classifier(scenario.grasp_model), period, offset_s=STAGE_DELAY))
    evidence = builder.AddNamedSystem("topology_evidence", TopologyEvidence(
        loop.topology_frames, loop.filter.min_confidence, period, offset_s=2 * STAGE_DELAY))
    estimator = builder.AddNamedSystem("object_pose_estimator", ObjectPoseEstimator(station_plant.receiver_hand))
    target_filter = builder.AddNamedSystem("target_filter", TargetPoseFilter(loop.filter, period,
                                                                             offset_s=3 * STAGE_DELAY))
    keypoints, confidence = detector.GetOutputPort("p_WK"), detector.GetOutputPort("confidence")
    builder.Connect(keypoints, classifier.GetInputPort("keypoints"))
    builder.Connect(keypoints, estimator.GetInputPort("keypoints"))
    for name in ("topology", "uncertain"):
        builder.Connect(classifier.GetOutputPort(name), evidence.GetInputPort(name))
    builder.Connect(confidence, evidence.GetInputPort("confidence"))
    builder.Connect(evidence.GetOutputPort("topology"), estimator.GetInputPort("topology"))
    builder.Connect(estimator.GetOutputPort("X_WT"), target_filter.GetInputPort("X_WT_measured"))
    builder.Connect(confidence, target_filter.GetInputPort("confidence"))
    builder.Connect(evidence.GetOutputPort("topology"), target_filter.GetInputPort("topology"))
    if loop.filter.near_robot_gate > 0:
        builder.Connect(detector.GetOutputPort("near_robot_confidence"),
                        target_filter.GetInputPort("near_robot_confidence"))
    for port, name in ((keypoints, "camera_keypoints.p_WK"), (detector.GetOutputPort("status"), "camera_keypoints.status"),
                       (confidence, "camera_keypoints.confidence"),
                       (evidence.GetOutputPort("topology"), "grasp.topology"),
                       (evidence.GetOutputPort("uncertain"), "grasp.uncertain"),
                       (classifier.GetOutputPort("topology"), "grasp.frame_topology"),
                       (classifier.GetOutputPort("probabilities"), "grasp.probabilities"),
                       (estimator.GetOutputPort("X_WT"), "target.X_WT_measured"),
                       (target_filter.GetOutputPort("velocity"), "target.velocity"),
                       (target_filter.GetOutputPort("uncertainty"), "target.uncertainty"),
                       (target_filter.GetOutputPort("occluded"), "target.occluded")):
        builder.ExportOutput(port, name)
    return target_filter.GetOutputPort("X_WT")
