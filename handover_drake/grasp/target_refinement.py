"""Backing the estimated target out of the receiver's fingers (a refinement of paper eq. 1).

Eq. 1 puts the object's centre midway between the thumb tip and the contact finger. A
receiver whose hand is flexed more than its object needs leaves no room there: the
object, placed exactly at the target, cuts into the fingers or the palm
(``benchmarks/target_clearance.py``: 8.5 % of the evaluation's receivers), and no
controller hands it over without touching the hand. The refinement sees the hand as the
keypoints give it, nothing else: capsules of radius ``FINGER_RADIUS`` around every bone
(``hand.keypoints.BONES``: wrist to each finger base, then along each finger; the
thumb's last bone ends ``FINGER_RADIUS`` short of its tip keypoint, which the SVH's
keypoint map puts on the thumb's surface, the other fingers' tips on their axes). The
object's shape is read from its own SDF with Drake's parser
(sphere, cylinder or box). If some capsule comes nearer than ``margin`` to the object
at the target, the target slides back along the object's approach direction
(``object_holds.approach_direction``), in steps of ``STEP``, to the first pose that
clears every capsule by ``margin``; at most ``max_shift``, and if none clears, the pose
of largest clearance within it. A target with room is left as it is.

``refined_object_pose`` first moves the eq. 1 pose by the topology's ``HOLD_OFFSETS_T``
(where the closing hand holds the object better, measured by the closing check on
receivers outside the evaluation's seeds), then applies ``clear_of_fingers``.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from pydrake.geometry import Box, Cylinder, SceneGraph, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from handover_drake.grasp.pose_estimation import estimate_object_pose
from handover_drake.grasp.topologies import get_topology
from handover_drake.hand.keypoints import BONES, FINGERTIPS
from handover_drake.models import add_package, model_url
from handover_drake.object_holds import approach_direction

FINGER_RADIUS = 0.0095  # m: a finger's half thickness (SVH proximal links, an adult's fingers)
STEP = 0.001  # m
DEFAULT_MARGIN = 0.0  # m
DEFAULT_MAX_SHIFT = 0.03  # m
# Where the closing hand holds the object better than at eq. 1's point (m, in T), by the
# closing check (benchmarks/closing_tolerance.py) on receivers outside the evaluation's
# seeds. rc: the disk 6 mm toward the wrist along its axis and 3 mm along -y (12
# receivers: held 9 at eq. 1's point, 12 at 4 and at 8 mm along (0, -0.5, -0.85)). wt: the
# card 2 mm deeper between the thumb and the index, along (1, 1, 0) (24 receivers: held 22
# at eq. 1's point, 24 at 2 and at 4 mm along x, y, (1, 1, 0) or (1, 1, 1), one touching
# at every offset). wp, rp: 2 mm deeper along the approach (-x), as the evaluation's hand
# closes when the object is 3 mm away (``evaluate.CLOSING_GATE``), i.e. about 3 mm back
# along the approach (24 receivers, held at -3, -2, 0, +1, +3 mm along x: wp 23, 23, 23,
# 21, 19; rp 21, 21, 21, 21, 16).
HOLD_OFFSETS_T: dict[str, tuple[float, float, float]] = {"rc": (0.0, -0.003, -0.0051),
                                                         "wt": (0.0014142, 0.0014142, 0.0),
                                                         "wp": (-0.002, 0.0, 0.0),
                                                         "rp": (-0.002, 0.0, 0.0)}
_POINTS_PER_BONE = 8
_THUMB_TIP = FINGERTIPS["thumb"]


def _shape_sdf(shape):
    """A vectorised signed distance (m) of points (N, 3) in the object frame to ``shape``."""
    if isinstance(shape, Sphere):
        radius = shape.radius()
        return lambda p: np.linalg.norm(p, axis=1) - radius
    if isinstance(shape, Cylinder):
        radius, half_length = shape.radius(), 0.5 * shape.length()

        def cylinder(p):
            d = np.column_stack([np.linalg.norm(p[:, :2], axis=1) - radius, np.abs(p[:, 2]) - half_length])
            return np.minimum(d.max(axis=1), 0.0) + np.linalg.norm(np.maximum(d, 0.0), axis=1)
        return cylinder
    if isinstance(shape, Box):
        half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])

        def box(p):
            q = np.abs(p) - half
            return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
        return box
    raise ValueError(f"target refinement knows spheres, cylinders and boxes, not {type(shape).__name__}")


@cache
def object_sdf(object_name: str):
    """The signed distance function of the collision shape of ``models/sdf/objects/<name>.sdf``."""
    plant = MultibodyPlant(0.0)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    model = add_package(Parser(plant)).AddModelsFromUrl(model_url(f"objects/{object_name}.sdf"))[0]
    body = plant.GetBodyByName("object", model)
    geometries = plant.GetCollisionGeometriesForBody(body)
    if len(geometries) != 1:
        raise ValueError(f"object {object_name!r} has {len(geometries)} collision shapes; refinement needs one")
    inspector = scene_graph.model_inspector()
    X_BG = inspector.GetPoseInFrame(geometries[0])
    if not X_BG.IsExactlyIdentity():
        raise ValueError(f"object {object_name!r}: its collision shape is not at the body frame")
    return _shape_sdf(inspector.GetShape(geometries[0]))


def finger_points(keypoints: np.ndarray) -> np.ndarray:
    """Points (M, 3) along the bones' axes; capsules of radius FINGER_RADIUS around them
    model the hand (the thumb's last bone stops FINGER_RADIUS short of its tip keypoint,
    which lies on the thumb's surface; the other tips lie on their fingers' axes)."""
    keypoints = np.asarray(keypoints, dtype=float).reshape(21, 3)
    t = np.linspace(0.0, 1.0, _POINTS_PER_BONE)[:, None]
    points = []
    for parent, child in BONES:
        a, b = keypoints[parent], keypoints[child]
        if child == _THUMB_TIP:
            length = np.linalg.norm(b - a)
            b = a + (b - a) * max(length - FINGER_RADIUS, 0.0) / max(length, 1e-9)
        points.append(a + t * (b - a))
    return np.concatenate(points)


def _clearance(X_WO: RigidTransform, p_WP: np.ndarray, sdf) -> float:
    return float(sdf(X_WO.inverse().multiply(p_WP.T).T).min() - FINGER_RADIUS)


def keypoint_clearance(X_WO: RigidTransform, keypoints: np.ndarray, object_name: str) -> float:
    """The smallest distance (m) between the object at X_WO and the keypoints' finger
    capsules (``finger_points``); negative where they overlap."""
    return _clearance(X_WO, finger_points(keypoints), object_sdf(object_name))


def clear_of_fingers(X_WT: RigidTransform, keypoints, topology: str, margin: float = DEFAULT_MARGIN,
                     max_shift: float = DEFAULT_MAX_SHIFT) -> RigidTransform:
    """X_WT, slid back along the object's approach direction until the object clears the
    keypoints' finger capsules by ``margin`` (m); see the module docstring."""
    object_name = get_topology(topology).object_name
    u = approach_direction(object_name)
    p_WP, sdf = finger_points(keypoints), object_sdf(object_name)
    best, best_clearance = X_WT, -np.inf
    for shift in np.arange(0.0, max_shift + 0.5 * STEP, STEP):
        X = X_WT @ RigidTransform(shift * u)
        clearance = _clearance(X, p_WP, sdf)
        if clearance >= margin:
            return X
        if clearance > best_clearance:
            best, best_clearance = X, clearance
    return best


def refined_object_pose(keypoints, topology: str) -> RigidTransform:
    """The target of a hand (21, 3) and a topology: paper eq. 1 / the "wt" rule
    (``pose_estimation.estimate_object_pose``), moved by the topology's ``HOLD_OFFSETS_T``,
    then ``clear_of_fingers``."""
    keypoints = np.asarray(keypoints, dtype=float).reshape(21, 3)
    X_WT = estimate_object_pose(keypoints, topology) @ RigidTransform(HOLD_OFFSETS_T.get(topology, np.zeros(3)))
    return clear_of_fingers(X_WT, keypoints, topology)
