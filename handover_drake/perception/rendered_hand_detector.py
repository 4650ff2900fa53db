"""Simulated-camera backend: fit a receiver hand's actuated joint angles to an RGB-D render.

Model-based, no training, CPU only. The hand's base pose in the camera frame ``X_CH``
is known (the station welds the hand); only the fingers are estimated:

1. segment the hand pixels: skin colour (the receiver's ``skin_hue_range``; or a segmentation
   given to ``detect_pixels``, e.g. the hand's render labels) and a valid depth within
   ``max_range_m`` of the hand base;
2. back-project them with the intrinsics to a point cloud, expressed in the hand base
   frame H;
3. fit the actuated joints by damped Gauss-Newton (the analytic Jacobian, joint
   limits by clipping) on two residuals: each observed point's signed distance to the
   hand model (the union of the hand's capsules, spheres and boxes), and, for points along
   the model's finger axes, how far (metres, through a distance transform of the mask)
   their projection lies from the nearest hand pixel where nothing occludes them;
4. keypoints = kinematics of the fitted joints, in C. Confidence from the fit's RMS.

With ``track_position`` (a receiver whose hand moves, ``hand.receiver_motion``) the hand's
base position is fitted too, three more unknowns beside the joints (its orientation stays
the known one): each frame starts from the last fit, the segmentation looks around the
last position; a fit that stays above ``TRACK_RETRY_RMS_M`` is tried again with the base alone
in the last good posture, and the first frame (or one still bad) starts from the offset that
puts the model's centre on the hand pixels' centre.
"""

from __future__ import annotations

import cv2
import numpy as np
from pydrake.geometry import Box, Capsule, Role, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable

from handover_drake.hand.keypoints import NUM_KEYPOINTS
from handover_drake.hand.receivers import DEFAULT_RECEIVER, ReceiverKinematics, get_receiver
from handover_drake.perception.detector import (
    CameraIntrinsics,
    DetectionStatus,
    HandDetection,
    HandKeypointDetectorBackend,
)
from handover_drake.perception.image_io import BadImageError, to_rgb8

# Skin colour in OpenCV HSV beside the receiver's hue range (H in 0..180).
SKIN_MIN_SATURATION = 50
SKIN_MIN_VALUE = 40
OUTLIER_CAP_M = 0.03  # a point farther than this from the model counts as this far (robust to mis-segmentation)
AXIS_SAMPLES_PER_CAPSULE = 4
_AXIS_T = np.linspace(0.0, 1.0, AXIS_SAMPLES_PER_CAPSULE)
FREE_SPACE_WEIGHT = 0.5
OCCLUSION_MARGIN_M = 0.01
CONVERGED_DECREASE = 0.01  # a fit's step that lowers its cost by less than this share ends it
MAX_GAP_M = 0.05  # a model axis point farther than this from the hand pixels counts as this far
RETRY_RMS_M = 0.002  # a correct fit leaves ~0.4 mm RMS (depth/pixel quantisation)
# A tracked fit (track_position) above this restarts: a moving hand's fit from the last one
# stays in a wrong finger posture at 1-1.6 mm RMS, where a right one leaves 0.02-0.1 mm.
TRACK_RETRY_RMS_M = 0.0005
CONFIDENCE_RMS_SCALE_M = 0.008  # confidence = exp(-(rms / scale)^2)


class _HandModel(ReceiverKinematics):
    """A receiver hand's visual shapes and keypoints as functions of its actuated joints, in base_link H."""

    def __init__(self, receiver: str):
        super().__init__(get_receiver(receiver))
        plant = self.plant
        inspector = self.scene_graph.model_inspector()
        self.capsules, self.spheres, self.boxes = [], [], []  # (body, X_BG, size...)
        for body_index in plant.GetBodyIndices(self.model_instance):
            body = plant.get_body(body_index)
            frame_id = plant.GetBodyFrameIdIfExists(body_index)
            if frame_id is None:
                continue
            for geometry_id in inspector.GetGeometries(frame_id, Role.kPerception):
                shape = inspector.GetShape(geometry_id)
                X_BG = inspector.GetPoseInFrame(geometry_id)
                if isinstance(shape, Capsule):
                    self.capsules.append((body, X_BG, shape.radius(), shape.length()))
                elif isinstance(shape, Sphere):
                    self.spheres.append((body, X_BG, shape.radius()))
                elif isinstance(shape, Box):
                    self.boxes.append((body, X_BG, np.asarray(shape.size()) / 2))
        self.capsule_radii = np.array([c[2] for c in self.capsules])
        self.sphere_radii = np.array([s[2] for s in self.spheres])
        # Points on the bodies, (3, K) in B: each capsule's two axis ends, each sphere's centre.
        self._points_B = [(body, np.column_stack([X_BG.multiply([0.0, 0.0, -length / 2]),
                                                  X_BG.multiply([0.0, 0.0, length / 2])]))
                          for body, X_BG, _, length in self.capsules]
        self._points_B += [(body, X_BG.translation().reshape(3, 1)) for body, X_BG, _ in self.spheres]
        # The plant's positions are linear in the actuated joints (the couplings): q_plant = M q.
        joints = len(self.receiver.lower)
        self._positions = np.column_stack([self._plant_positions(np.eye(joints)[i]) for i in range(joints)])
        if np.any(self._plant_positions(np.zeros(joints))):
            raise ValueError("the rendered detector needs a hand whose joint angles are zero at zero actuation")

    def _plant_positions(self, q: np.ndarray) -> np.ndarray:
        self.receiver.set_posture(self.plant, self.context, self.model_instance, q)
        return self.plant.GetPositions(self.context)

    def shapes(self, q: np.ndarray, jacobian: bool = False):
        """(capsule endpoints a, b (M, 3), sphere centres (S, 3)) in H for joints ``q``, which it
        sets in the model's context; with ``jacobian`` also their derivatives (M, 3, joints),
        (M, 3, joints), (S, 3, joints)."""
        plant, context, world = self.plant, self.context, self.plant.world_frame()
        plant.SetPositions(context, self._positions @ q)
        points = np.hstack([plant.CalcPointsPositions(context, body.body_frame(), p_B, world)
                            for body, p_B in self._points_B]).T
        m = len(self.capsules)
        a, b, centres = points[0:2 * m:2], points[1:2 * m:2], points[2 * m:]
        if not jacobian:
            return a, b, centres
        J = self.point_jacobians(self._points_B).reshape(-1, 3, len(self.receiver.lower))
        return a, b, centres, J[0:2 * m:2], J[1:2 * m:2], J[2 * m:]

    def point_jacobians(self, body_points) -> np.ndarray:
        """(3K, joints): d p_H / d q of the points (body, (3, k) in B) fixed in their bodies, at the
        context's posture (rows x, y, z per point)."""
        world = self.plant.world_frame()
        return np.vstack([self.plant.CalcJacobianTranslationalVelocity(
            self.context, JacobianWrtVariable.kQDot, body.body_frame(), p_B, world, world)
            for body, p_B in body_points]) @ self._positions

    def box_distances(self, p_H: np.ndarray, gradient: bool = False):
        """(N, B) signed distances of points p_H (N, 3) to the hand's boxes at the context's posture
        (the last ``shapes``); with ``gradient`` also their gradients (N, B, 3) with respect to the points."""
        d, g = [], []
        for body, X_BG, half in self.boxes:
            X_HG = self.plant.EvalBodyPoseInWorld(self.context, body).multiply(X_BG)
            R_HG = X_HG.rotation().matrix()
            p_G = (p_H - X_HG.translation()) @ R_HG
            local = np.abs(p_G) - half
            outside = np.maximum(local, 0.0)
            length = np.linalg.norm(outside, axis=1)
            d.append(length + np.minimum(local.max(axis=1), 0.0))
            if gradient:  # outside: from the nearest surface point; inside: the nearest face's normal
                face = np.eye(3)[np.argmax(local, axis=1)]
                g_G = np.where((length > 0)[:, None], outside / np.maximum(length, 1e-12)[:, None], face) * np.sign(p_G)
                g.append(g_G @ R_HG.T)
        d = np.column_stack(d) if d else np.zeros((len(p_H), 0))
        return (d, np.stack(g, axis=1) if g else np.zeros((len(p_H), 0, 3))) if gradient else d


def _segment_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, M) distances from points p (N, 3) to segments a-b (M, 3) and the closest points'
    parameters t (N, M) along them."""
    ab = b - a
    t = np.clip(np.einsum("nmk,mk->nm", p[:, None, :] - a[None], ab) / np.einsum("mk,mk->m", ab, ab), 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(p[:, None, :] - closest, axis=2), t


class RenderedHandDetector(HandKeypointDetectorBackend):
    """A receiver hand's keypoints from a colour + depth render (model fitting; CPU; no downloads).

    ``X_CH``: the pose of the hand's base_link in the camera frame C (set it before each
    ``detect`` when the camera moves). ``detect`` needs ``depth`` (metres, 0/NaN/inf = no
    return) and ``intrinsics``; without them the status is BAD_IMAGE. NO_HAND when fewer
    than ``min_hand_pixels`` skin pixels lie within ``max_range_m`` of the hand base.
    The fit starts from the previous estimate (when ``warm_start``), an open hand and a
    half-closed one, and keeps the best; when its RMS exceeds ``RETRY_RMS_M`` it also
    starts from every grasp template posture (slower, ~1-2 s). ``extras`` holds ``q`` (fitted joints), ``rms_m`` and
    ``hand_pixels``. ``receiver`` names the hand (``hand.receivers``).

    ``track_position``: the base position is fitted as well (module docstring), ``X_CH``
    follows the fit (its orientation kept), the confidence is scaled by the share of the model's
    finger axes that something in front hides (``extras``: ``hidden_share``; the robot coming
    near) and ``extras`` holds ``p_CH``; a frame with a
    previous fit starts from it alone, and only when its RMS exceeds ``TRACK_RETRY_RMS_M`` from
    the base alone in the last good posture, then the other starts and then the grasp templates
    too (once, as a rule: the next frames start from the fit it finds).
    """

    name = "rendered"

    def __init__(self, X_CH: RigidTransform, *, iterations: int = 8, min_hand_pixels: int = 80,
                 max_points: int = 300, max_range_m: float = 0.3, warm_start: bool = True, seed: int = 0,
                 receiver: str = DEFAULT_RECEIVER, track_position: bool = False):
        if iterations < 1 or min_hand_pixels < 1 or max_points < 10:
            raise ValueError(f"need iterations >= 1, min_hand_pixels >= 1, max_points >= 10; got "
                             f"{iterations}, {min_hand_pixels}, {max_points}")
        self.X_CH = X_CH
        self.iterations = iterations
        self.min_hand_pixels = min_hand_pixels
        self.max_points = max_points
        self.max_range_m = max_range_m
        self.warm_start = warm_start
        self.track_position = track_position
        self._rng = np.random.default_rng(seed)
        self._model = _HandModel(receiver)
        self._previous_q: np.ndarray | None = None
        self._good_q: np.ndarray | None = None  # the last fit within TRACK_RETRY_RMS_M (track_position)
        self._base_step = np.zeros(3)  # the base's move between the last two frames (track_position)
        self._hidden_share = 0.0

    def skin_pixels(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W) bool: the skin-coloured pixels of ``rgb`` (the receiver's ``skin_hue_range``)."""
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
        hue_range = self._model.receiver.skin_hue_range
        return ((hsv[..., 0] >= hue_range[0]) & (hsv[..., 0] <= hue_range[1])
                & (hsv[..., 1] >= SKIN_MIN_SATURATION) & (hsv[..., 2] >= SKIN_MIN_VALUE))

    def near_hand(self, pixels: np.ndarray, depth: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
        """(H, W) bool: the ``pixels`` with a depth return within ``max_range_m`` of the hand base
        (anywhere while ``track_position`` has no fit yet)."""
        valid = pixels & np.isfinite(depth) & (depth > 0)
        if self.track_position and self._previous_q is None:
            return valid  # acquiring a moving hand: it may be anywhere in the view
        rows, columns = np.nonzero(valid)
        p_C = self._back_project(depth[rows, columns], rows, columns, intrinsics)
        valid[rows, columns] = np.linalg.norm(p_C - self.X_CH.translation(), axis=1) < self.max_range_m
        return valid

    @staticmethod
    def _back_project(depth: np.ndarray, rows: np.ndarray, columns: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
        """(N, 3) camera-frame points of the pixels (rows, columns) at their ``depth`` (N,)."""
        return np.column_stack([(columns - intrinsics.cx) / intrinsics.fx * depth,
                                (rows - intrinsics.cy) / intrinsics.fy * depth, depth])

    def reset(self) -> None:
        """Forget the previous estimate (the next fit starts from an open hand only)."""
        self._previous_q = self._good_q = None
        self._base_step = np.zeros(3)

    def detect(self, rgb, depth=None, intrinsics: CameraIntrinsics | None = None) -> HandDetection:
        try:
            rgb = to_rgb8(rgb, max_side=1 << 30).rgb
        except BadImageError as exc:
            return HandDetection.not_found(DetectionStatus.BAD_IMAGE, str(exc))
        return self.detect_pixels(self.skin_pixels(rgb), depth, intrinsics)

    def detect_pixels(self, pixels: np.ndarray, depth, intrinsics: CameraIntrinsics | None) -> HandDetection:
        """``detect`` on a segmentation given instead of the colour image's skin pixels: ``pixels``
        (H, W) bool, e.g. the hand's pixels in a render's label image."""
        if depth is None or intrinsics is None:
            return HandDetection.not_found(DetectionStatus.BAD_IMAGE, "the rendered detector needs depth and intrinsics")
        depth = np.asarray(depth)
        depth = depth.astype(float) / 1000.0 if depth.dtype == np.uint16 else depth.astype(float)
        depth = depth.reshape(depth.shape[0], depth.shape[1])
        if depth.shape != pixels.shape or pixels.shape != (intrinsics.height, intrinsics.width):
            return HandDetection.not_found(DetectionStatus.BAD_IMAGE, f"image {pixels.shape}, depth {depth.shape} and "
                                           f"intrinsics {intrinsics.height}x{intrinsics.width} disagree")
        mask = self.near_hand(pixels, depth, intrinsics)
        rows, columns = np.nonzero(mask)
        if len(rows) < self.min_hand_pixels:
            return HandDetection.not_found(DetectionStatus.NO_HAND, f"{len(rows)} hand pixels (< {self.min_hand_pixels})")
        count = len(rows)
        if count > self.max_points:
            chosen = self._rng.choice(count, self.max_points, replace=False)
            rows, columns = rows[chosen], columns[chosen]
        p_C = self._back_project(depth[rows, columns], rows, columns, intrinsics)
        X_HC = self.X_CH.inverse()
        p_H = X_HC.multiply(p_C.T).T
        free = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 3).astype(float)
        receiver = self._model.receiver
        joints = len(receiver.lower)
        tracked = self.track_position and self._previous_q is not None
        if self.track_position:  # x = (q, d_H): the base moved by d_H in the prior base frame
            residual = lambda x, jacobian=False: self._residual(  # noqa: E731
                x[:joints], p_H, free, depth, intrinsics, x[joints:], jacobian)
            lower, upper = np.append(receiver.lower, [-np.inf] * 3), np.append(receiver.upper, [np.inf] * 3)
        else:
            residual = lambda q, jacobian=False: self._residual(q, p_H, free, depth, intrinsics, jacobian=jacobian)  # noqa: E731
            lower, upper = receiver.lower, receiver.upper

        def start(q0):  # a joint start, with the centre-aligned base offset when tracking
            return np.append(q0, self._centre_offset(q0, p_H)) if self.track_position else q0

        fit = lambda x0: self._fit(residual, x0, lower, upper)  # noqa: E731
        starts = [start(np.zeros(joints)), start(0.5 * (receiver.lower + receiver.upper))]
        if tracked:  # from the last fit, its base moved on at the last frames' velocity
            x, cost = fit(np.append(self._previous_q, self._base_step))
            if self._rms(residual, x, len(p_H)) > TRACK_RETRY_RMS_M:  # the base alone in the last good posture, then all
                held = np.append(self._good_q, [-np.inf] * 3), np.append(self._good_q, [np.inf] * 3)
                x_base, _ = self._fit(residual, np.append(self._good_q, self._base_step), *held)
                x, cost = min([(x, cost), fit(x_base)], key=lambda f: f[1])
            if self._rms(residual, x, len(p_H)) > TRACK_RETRY_RMS_M:
                x, cost = min([(x, cost)] + [fit(x0) for x0 in starts], key=lambda f: f[1])
        else:
            if self.warm_start and self._previous_q is not None:
                starts.insert(0, self._previous_q)
            x, cost = min((fit(x0) for x0 in starts), key=lambda f: f[1])
        rms = self._rms(residual, x, len(p_H))
        if rms > (TRACK_RETRY_RMS_M if tracked else RETRY_RMS_M):  # a local minimum (e.g. the thumb's opposition)
            templates = [*receiver.waiting_postures.values(), *receiver.closed_postures.values()]
            x, cost = min([(x, cost)] + [fit(start(q0)) for q0 in templates], key=lambda f: f[1])
            rms = self._rms(residual, x, len(p_H))
        q = x[:joints]
        self._previous_q = q
        if rms <= TRACK_RETRY_RMS_M or self._good_q is None:
            self._good_q = q
        extras = {"q": q, "rms_m": rms, "hand_pixels": count}
        if self.track_position:
            self._base_step = x[joints:] if tracked else np.zeros(3)
            self.X_CH = RigidTransform(self.X_CH.rotation(), self.X_CH.multiply(x[joints:]))
            extras["p_CH"] = self.X_CH.translation()
        keypoints_C = self.X_CH.multiply(self._model.keypoints(q).T).T
        confidence = float(np.exp(-(rms / CONFIDENCE_RMS_SCALE_M) ** 2))
        if self.track_position:  # a hand the robot half hides is a half-sure measurement
            extras["hidden_share"] = self._hidden_share
            confidence *= 1.0 - self._hidden_share
        confidence = np.full(NUM_KEYPOINTS, confidence)
        return HandDetection(keypoints_C=keypoints_C, confidence=confidence, handedness="right",
                             status=DetectionStatus.OK, keypoints_px=intrinsics.project(keypoints_C),
                             attempt="model_fit", extras=extras)

    def _centre_offset(self, q: np.ndarray, p_H: np.ndarray) -> np.ndarray:
        """The base offset (3, H) that moves the centre of the model's capsule axes at ``q`` onto
        the hand points' centre, less the model's half thickness along the view (the camera sees
        the near surface)."""
        a, b, _ = self._model.shapes(q)
        towards_camera = self.X_CH.inverse().translation() - p_H.mean(axis=0)
        towards_camera /= np.linalg.norm(towards_camera)
        surface = (0.5 * (a + b)).mean(axis=0) + self._model.capsule_radii.mean() * towards_camera
        return p_H.mean(axis=0) - surface

    def _residual(self, q, p_H, free, depth, intrinsics: CameraIntrinsics, d_H=None, jacobian: bool = False):
        """The residuals of module docstring step 3 at the joints ``q`` (and the base offset ``d_H``);
        with ``jacobian`` (r, J): J (rows, joints [+ 3]) their derivative, from the model's point
        Jacobians (``MultibodyPlant.CalcJacobianTranslationalVelocity``) and the distance transform's
        bilinear gradient (the occlusion test and the clipping held fixed)."""
        model = self._model
        shapes = model.shapes(q, jacobian)
        a, b, centres = shapes[:3]
        if d_H is not None:  # the model moved by d_H: the points move back instead (boxes and spheres too)
            p_H = p_H - d_H
        d_capsules, t = _segment_distances(p_H, a, b)
        boxes = model.box_distances(p_H, jacobian)
        d = np.concatenate([d_capsules - model.capsule_radii[None],
                            np.linalg.norm(p_H[:, None] - centres[None], axis=2) - model.sphere_radii[None],
                            boxes[0] if jacobian else boxes], axis=1)
        nearest = d.argmin(axis=1)
        d_nearest = d[np.arange(len(p_H)), nearest]
        data = np.clip(d_nearest, -OUTLIER_CAP_M, OUTLIER_CAP_M)
        axis_H = (a[:, None] + _AXIS_T[None, :, None] * (b - a)[:, None]).reshape(-1, 3)
        R_CH, p_CH = self.X_CH.rotation().matrix(), self.X_CH.translation()
        axis_C = (axis_H if d_H is None else axis_H + d_H) @ R_CH.T + p_CH
        z = np.maximum(axis_C[:, 2], 1e-3)
        u_free, v_free = intrinsics.fx * axis_C[:, 0] / z + intrinsics.cx, intrinsics.fy * axis_C[:, 1] / z + intrinsics.cy
        u = np.clip(u_free, 0, intrinsics.width - 1.001)
        v = np.clip(v_free, 0, intrinsics.height - 1.001)
        gap_px, gap_du, gap_dv = _bilinear(free, u, v)
        observed = depth[v.astype(int), u.astype(int)]
        occluded = np.isfinite(observed) & (observed > 0) & (observed < z - OCCLUSION_MARGIN_M) & (gap_px > 0)
        gap_m = np.where(occluded, 0.0, gap_px * z / intrinsics.fx)
        self._hidden_share = float(np.mean(occluded))  # of the last fit evaluated: the final one's in detect
        r = np.concatenate([data, FREE_SPACE_WEIGHT * np.minimum(gap_m, MAX_GAP_M)])
        if not jacobian:
            return r
        Ja, Jb, Jc = shapes[3:]
        joints = Ja.shape[2]
        J = np.zeros((len(r), joints + (0 if d_H is None else 3)))
        gradient_p = np.zeros_like(p_H)  # of the data residuals with respect to their points
        inside = np.abs(d_nearest) < OUTLIER_CAP_M
        m, n_spheres = len(a), len(centres)
        rows = np.flatnonzero(inside & (nearest < m))  # nearest a capsule: its closest axis point moves
        k = nearest[rows]
        s = t[rows, k][:, None]
        normal = _unit(p_H[rows] - (a[k] + s * (b[k] - a[k])))
        J[rows, :joints] = -np.einsum("nk,nkj->nj", normal, (1 - s)[:, :, None] * Ja[k] + s[:, :, None] * Jb[k])
        gradient_p[rows] = normal
        rows = np.flatnonzero(inside & (nearest >= m) & (nearest < m + n_spheres))
        k = nearest[rows] - m
        normal = _unit(p_H[rows] - centres[k])
        J[rows, :joints] = -np.einsum("nk,nkj->nj", normal, Jc[k])
        gradient_p[rows] = normal
        for box, (body, _, _) in enumerate(model.boxes):  # a box moves with its body's material points
            rows = np.flatnonzero(inside & (nearest == m + n_spheres + box))
            if not len(rows):
                continue
            gradient = boxes[1][rows, box]
            p_B = model.plant.EvalBodyPoseInWorld(model.context, body).inverse().multiply(p_H[rows].T)
            J_points = model.point_jacobians([(body, p_B)]).reshape(len(rows), 3, joints)
            J[rows, :joints] = -np.einsum("nk,nkj->nj", gradient, J_points)
            gradient_p[rows] = gradient
        if d_H is not None:  # the points move back by d_H
            J[:len(data), joints:] = -gradient_p
        J_axis = ((1 - _AXIS_T)[None, :, None, None] * Ja[:, None] + _AXIS_T[None, :, None, None] * Jb[:, None]).reshape(-1, 3, joints)
        if d_H is not None:
            J_axis = np.concatenate([J_axis, np.broadcast_to(np.eye(3), (len(J_axis), 3, 3))], axis=2)
        x, y = axis_C[:, 0], axis_C[:, 1]
        du = np.where((u_free == u)[:, None], np.stack([intrinsics.fx / z, 0 * z, -intrinsics.fx * x / z ** 2], 1), 0.0)
        dv = np.where((v_free == v)[:, None], np.stack([0 * z, intrinsics.fy / z, -intrinsics.fy * y / z ** 2], 1), 0.0)
        d_gap = (z / intrinsics.fx)[:, None] * (gap_du[:, None] * du + gap_dv[:, None] * dv)
        d_gap[:, 2] += gap_px / intrinsics.fx
        d_gap[occluded | (gap_m >= MAX_GAP_M)] = 0.0
        J[len(data):] = FREE_SPACE_WEIGHT * np.einsum("nk,nkj->nj", d_gap @ R_CH, J_axis)
        return r, J

    @staticmethod
    def _rms(residual, q: np.ndarray, num_points: int) -> float:
        return float(np.sqrt(np.mean(residual(q)[:num_points] ** 2)))

    def _fit(self, residual, q0: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, float]:
        """Damped Gauss-Newton from ``q0`` within [lower, upper] on ``residual(x, jacobian)``; at most
        ``iterations`` steps, ending after a step that lowers the cost by less than ``CONVERGED_DECREASE``."""
        q = np.clip(q0, lower, upper)
        r, J = residual(q, True)
        cost, damping = float(r @ r), 1e-4
        for _ in range(self.iterations):
            JtJ, Jtr = J.T @ J, J.T @ r
            for _attempt in range(4):
                dq = -np.linalg.solve(JtJ + damping * (np.diag(np.diag(JtJ)) + 1e-9 * np.eye(len(q))), Jtr)
                q_new = np.clip(q + dq, lower, upper)
                r_new, J_new = residual(q_new, True)
                if float(r_new @ r_new) < cost:
                    converged = cost - float(r_new @ r_new) < CONVERGED_DECREASE * cost
                    q, r, J, cost, damping = q_new, r_new, J_new, float(r_new @ r_new), damping * 0.3
                    break
                damping *= 10.0
            else:
                break
            if converged:
                break
        return q, cost


def _unit(vectors: np.ndarray) -> np.ndarray:
    return vectors / np.maximum(np.linalg.norm(vectors, axis=1, keepdims=True), 1e-12)


def _bilinear(image: np.ndarray, u: np.ndarray, v: np.ndarray):
    """The image bilinearly interpolated at (u, v) and its derivatives along u and v."""
    u0, v0 = np.floor(u).astype(int), np.floor(v).astype(int)
    du, dv = u - u0, v - v0
    i00, i01, i10, i11 = image[v0, u0], image[v0, u0 + 1], image[v0 + 1, u0], image[v0 + 1, u0 + 1]
    value = (1 - du) * (1 - dv) * i00 + du * (1 - dv) * i01 + (1 - du) * dv * i10 + du * dv * i11
    return value, (1 - dv) * (i01 - i00) + dv * (i11 - i10), (1 - du) * (i10 - i00) + du * (i11 - i01)


def hand_viewing_camera(X_WHand: RigidTransform, name: str = "hand_camera", *, distance_m: float = 0.38,
                        width: int = 320, height: int = 240, fps: float = 10.0):
    """A Drake ``CameraConfig`` (world-fixed, depth on) that frames the receiver hand at ``X_WHand``:
    it looks at the middle of the fingers from in front of the palm (base_link +y), a little
    from above and the thumb side, from ``distance_m`` away."""
    from pydrake.common.schema import Rotation, Transform
    from pydrake.math import RotationMatrix
    from pydrake.systems.sensors import CameraConfig

    target = X_WHand.multiply([0.0, 0.0, 0.12])
    R = X_WHand.rotation().matrix()
    direction = R @ np.array([-0.35, 1.0, 0.45])
    eye = target + distance_m * direction / np.linalg.norm(direction)
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    X_WB = RigidTransform(RotationMatrix(np.column_stack([right, down, forward])), eye)
    return CameraConfig(name=name, width=width, height=height, fps=fps, depth=True,
                        X_PB=Transform(base_frame="world", translation=X_WB.translation(),
                                       rotation=Rotation(X_WB.rotation())))
