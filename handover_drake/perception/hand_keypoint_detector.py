"""HandKeypointDetector: a hand keypoint backend run on the camera's images at the camera rate."""

from __future__ import annotations

import cv2
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageLabel16I, ImageRgba8U

from handover_drake.hand.keypoints import NUM_KEYPOINTS
from handover_drake.perception.detector import (
    CameraIntrinsics,
    DetectionStatus,
    HandKeypointDetectorBackend,
)

STATUS_CODES: tuple[DetectionStatus, ...] = tuple(DetectionStatus)  # status output value = index here
_STATUS = 3 * NUM_KEYPOINTS  # the state: p_WK, the status, the confidence, the near-robot confidence
ROBOT_MARGIN_PX = 4  # pixels: a keypoint this near a robot pixel counts as hidden by the robot


class HandKeypointDetector(LeafSystem):
    """Inputs ``color_image`` (ImageRgba8U), ``depth_image`` (ImageDepth32F, metres) and
    ``X_WB`` (RigidTransform: the camera body pose, e.g. an RgbdSensor's body pose port);
    outputs ``p_WK`` (63: the 21 keypoints, world frame, row-major (21, 3)), ``status``
    (1: the index of the detection's ``DetectionStatus`` in ``STATUS_CODES``) and
    ``confidence`` (1: the latest frame's mean keypoint confidence, 0 when it found no hand) and
    ``near_robot_confidence`` (1: that of a frame the robot rule below discarded, else 0).

    Every ``period_s`` (and at initialization) a discrete update runs ``backend.detect``
    on the images with ``intrinsics`` and stores the result in the state; the outputs
    read the state only. ``X_BC`` is the camera frame in the body (CameraConfig's render
    camera ``core().sensor_pose_in_camera_body()``). When ``X_WHand`` is given and the
    backend has an ``X_CH`` attribute (the rendered detector), it is updated from the
    camera pose before each detection (once only, for a backend that ``track_position``: it
    follows the hand itself). ``p_WK`` holds the last found keypoints (NaN before the first)
    while ``status`` and ``confidence`` give the latest frame's outcome.

    ``self_labels`` (the render labels of the robot's own bodies and what it holds) adds an
    input ``label_image`` (ImageLabel16I) and a self-filter: those pixels are painted black
    before the detection, so that nothing of the robot is taken for the hand (the held ball
    is skin-coloured), while the depth image keeps them (they still occlude the hand). The
    robot hiding the hand is detected too: a frame in which any of the last found keypoints
    lies within ``robot_margin_px`` pixels (default ``ROBOT_MARGIN_PX``; None: no such rule) of a
    robot pixel has confidence 0 (no measurement: with the robot at the hand, a fit on the skin
    colour's segmentation put the fingers 2-5 cm wrong at a good RMS); its fit's confidence is
    ``near_robot_confidence``, for a consumer that checks such a frame itself (``TargetPoseFilter``'s
    ``near_robot_gate``).

    ``hand_labels`` (the render labels of the hand's bodies; needs ``self_labels`` and a backend
    with ``detect_pixels``, the rendered detector) segments the hand by its labels instead of its
    colour: the system then has no ``color_image`` input and the camera renders no colour image.
    """

    def __init__(self, backend: HandKeypointDetectorBackend, intrinsics: CameraIntrinsics, period_s: float,
                 X_BC: RigidTransform = RigidTransform(), X_WHand: RigidTransform | None = None,
                 self_labels=(), hand_labels=(), robot_margin_px: int | None = ROBOT_MARGIN_PX):
        super().__init__()
        if period_s <= 0:
            raise ValueError(f"period_s must be positive, got {period_s}")
        if len(hand_labels) and not (len(self_labels) and hasattr(backend, "detect_pixels")):
            raise ValueError(f"hand_labels need self_labels and a backend that segments by labels (detect_pixels); "
                             f"the {backend.name!r} backend with {len(self_labels)} self labels does not")
        self._backend = backend
        self._intrinsics = intrinsics
        self._X_BC = X_BC
        self._X_WHand = X_WHand
        if robot_margin_px is not None and robot_margin_px < 0:
            raise ValueError(f"robot_margin_px must be >= 0 or None, got {robot_margin_px}")
        self._robot_margin_px = robot_margin_px
        self._hand_labels = np.asarray(sorted(hand_labels), dtype=np.int16)
        if not len(self._hand_labels):
            self._color = self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        self._depth = self.DeclareAbstractInputPort("depth_image", AbstractValue.Make(ImageDepth32F()))
        self._X_WB = self.DeclareAbstractInputPort("X_WB", AbstractValue.Make(RigidTransform()))
        self._self_labels = np.asarray(sorted(self_labels), dtype=np.int16)
        if len(self._self_labels):
            self._label = self.DeclareAbstractInputPort("label_image", AbstractValue.Make(ImageLabel16I()))
        initial = np.concatenate([np.full(3 * NUM_KEYPOINTS, np.nan),
                                  [STATUS_CODES.index(DetectionStatus.NO_HAND), 0.0, 0.0]])
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        for name, part in (("p_WK", slice(0, _STATUS)), ("status", slice(_STATUS, _STATUS + 1)),
                           ("confidence", slice(_STATUS + 1, _STATUS + 2)),
                           ("near_robot_confidence", slice(_STATUS + 2, _STATUS + 3))):
            self.DeclareVectorOutputPort(name, BasicVector(part.stop - part.start),
                                         lambda c, o, part=part: o.SetFromVector(
                                             c.get_discrete_state(self._state).value()[part]),
                                         prerequisites_of_calc={self.xd_ticket()})
        self._hand_placed = False

    def _update(self, context, discrete_state) -> EventStatus:
        X_WC = self._X_WB.Eval(context).multiply(self._X_BC)
        tracks = getattr(self._backend, "track_position", False)
        if self._X_WHand is not None and hasattr(self._backend, "X_CH") and not (tracks and self._hand_placed):
            self._backend.X_CH = X_WC.inverse().multiply(self._X_WHand)
            self._hand_placed = True
        depth = self._depth.Eval(context).data
        depth = depth.reshape(depth.shape[:2])
        previous = context.get_discrete_state(self._state).value()
        hidden = 0.0
        if len(self._self_labels):
            labels = self._label.Eval(context).data[:, :, 0]
            robot = np.isin(labels, self._self_labels)
            if self._robot_margin_px is not None:
                hidden = self._hidden_by_robot(robot, X_WC, previous[:_STATUS].reshape(NUM_KEYPOINTS, 3))
        if len(self._hand_labels):
            detection = self._backend.detect_pixels(np.isin(labels, self._hand_labels), depth, self._intrinsics)
        else:
            rgb = self._color.Eval(context).data[:, :, :3]
            if len(self._self_labels):
                rgb = np.where(robot[:, :, None], 0, rgb).astype(np.uint8)
            detection = self._backend.detect(rgb, depth, self._intrinsics)
        p_WK = X_WC.multiply(detection.keypoints_C.T).T.reshape(-1) if detection.found else previous[:_STATUS]
        fit_confidence = float(np.mean(detection.confidence)) if detection.found else 0.0
        confidence, near_robot = (fit_confidence, 0.0) if hidden == 0.0 else (0.0, fit_confidence)
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            np.concatenate([p_WK, [STATUS_CODES.index(detection.status), confidence, near_robot]]))
        return EventStatus.Succeeded()

    def _hidden_by_robot(self, robot: np.ndarray, X_WC: RigidTransform, p_WK: np.ndarray) -> float:
        """The share of the keypoints ``p_WK`` (the last found; none yet: 0) whose pixels lie within
        ``robot_margin_px`` of a pixel of the robot (``robot``, (H, W) bool)."""
        if not np.all(np.isfinite(p_WK)):
            return 0.0
        near = cv2.dilate(robot.astype(np.uint8), np.ones((2 * self._robot_margin_px + 1,) * 2, np.uint8)) > 0
        p_C = X_WC.inverse().multiply(p_WK.T).T
        u, v = np.round(self._intrinsics.project(p_C)).astype(int).T
        inside = (p_C[:, 2] > 0) & (u >= 0) & (u < near.shape[1]) & (v >= 0) & (v < near.shape[0])
        return float(np.mean(inside & near[np.clip(v, 0, near.shape[0] - 1), np.clip(u, 0, near.shape[1] - 1)]))
