"""Moving the estimated target out of the receiver's hand (a refinement of paper eq. 1).

Eq. 1 puts the object's centre midway between the thumb tip and the contact finger; a
hand flexed more than its object needs then leaves no room there, and a power wrap's
point can lie far in front of the palm. The refinement sees the hand as the keypoints
give it, nothing else: capsules of the palm's ``finger_radius`` around every bone
(``hand.keypoints.BONES``; the thumb's last bone ends ``finger_radius`` short of its
tip keypoint, which the receiver's keypoint map puts on the thumb's surface), the palm
its ``depth`` in front of the plane of the wrist and knuckles, and the palm's square
radial edge beside the index knuckle as a strip of small balls (``palm_edge_points``).
The object's shape is read from its own SDF with Drake's parser (sphere, cylinder or box).

``refined_object_pose`` moves the eq. 1 pose by the receiver's ``offset_T`` of the topology
(its ``hand.receivers.TargetFit``), then
``clear_of_fingers`` (the smallest shift back along the object's approach direction, by
at most ``max_shift``, and across it, by at most ``lateral_reach``, that clears every
capsule by ``margin``; the shift of largest clearance if none does), then
``seat_in_palm`` (a wrap grasp's target toward the palm, to the fit's ``seat_gap``,
turning about the palm normal by up to its ``seat_tilt_deg`` where a curled fingertip blocks
the way). The palm's and fingers' sizes are the receiver's ``PalmGeometry`` (``palm``,
``hand.receivers``; default the default receiver's), the fits the receiver's, the other fitted
numbers live in ``handover_drake.tuning`` and the topologies' records, each with its provenance;
``benchmarks/target_clearance.py`` and ``benchmarks/closing_tolerance.py`` measure them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.geometry import Box, Cylinder, Sphere
from pydrake.math import RigidTransform, RotationMatrix

from handover_drake.grasp.object_symmetry import object_shape
from handover_drake.grasp.pose_estimation import estimate_object_pose
from handover_drake.grasp.preprocessing import palm_frame, palm_normal
from handover_drake.hand.keypoints import BONES, FINGERTIPS, KEYPOINT_INDEX, WRIST
from handover_drake.hand.receivers import DEFAULT_RECEIVER, PalmGeometry, Receiver, get_receiver
from handover_drake.hand.topologies import Topology, get_topology, topology_of_object
from handover_drake.tuning import (
    LATERAL_REACH,
    MAX_SHIFT,
    SEAT_DEPTH,
    SEAT_MARGIN,
    TILT_STEP_DEG,
)

# The receiver's hand as the keypoints give it: its palm and fingers' sizes (a PalmGeometry), by
# default the default receiver's. The palm's radial edge strip beside the index knuckle: the
# card's face touched this square edge in 8 % of the wt targets. The capsules' rounding cannot
# model it (capsules reaching it also reached 9.5 mm beyond it and moved the card out of its
# pinch: held 24 -> 12 of 24 validation receivers), so the edge is a strip of small balls under
# the face.
DEFAULT_PALM: PalmGeometry = get_receiver(DEFAULT_RECEIVER).palm
_PALM_GRID = 10  # points per side of the palm's grid (about 9 mm apart on the default receiver)
_EDGE_ROWS = 5  # rows of the strip, from beside the knuckle out to the edge (3 mm apart)
_EDGE_COLUMNS = 33  # points per row, from the knuckle toward the wrist (2 mm apart)
STEP = 0.001  # m
DEFAULT_MARGIN = 0.0  # m
DEFAULT_MAX_SHIFT = MAX_SHIFT
LATERAL_STEP = 0.002  # m
TILT_STEP = np.deg2rad(TILT_STEP_DEG)
_POINTS_PER_BONE = 8
_CHUNK = 512  # candidate shifts evaluated at once
_CHUNK_POINTS = 16384  # shifted points a signed distance evaluates at once (a few arrays fit in L2)
_BLOCK_CELL = 0.004  # m: the grid whose cells group the candidate shifts into blocks (_shift_blocks)
_PRUNE_SLACK = 1e-9  # m: added to the pruning bound of _shifted_clearances, against rounding
_THUMB_TIP = FINGERTIPS["thumb"]
_BONE_PARENTS, _BONE_CHILDREN = (np.array(ends) for ends in zip(*BONES))
_THUMB_BONE = int(np.flatnonzero(_BONE_CHILDREN == _THUMB_TIP)[0])
_BONE_STEPS = np.linspace(0.0, 1.0, _POINTS_PER_BONE)[None, :, None]  # (1, points, 1) along each bone


def approach_direction(object_name: str) -> np.ndarray:
    """The unit direction (3,) in T that ``object_name`` approaches its target from (its
    topology's ``approach_from_T``); ValueError naming an unknown object."""
    direction = np.asarray(topology_of_object(object_name).approach_from_T, dtype=float)
    return direction / np.linalg.norm(direction)


def _shape_sdf(shape):
    """A vectorised signed distance (m) to ``shape`` of the points whose object-frame
    coordinates are the arrays ``x, y, z`` (one shape, contiguous: a coordinate per array
    rather than points (N, 3), whose columns are strided): an array of that shape."""
    if isinstance(shape, Sphere):
        radius = shape.radius()
        return lambda x, y, z: np.sqrt(x * x + y * y + z * z) - radius
    if isinstance(shape, Cylinder):
        radius, half_length = shape.radius(), 0.5 * shape.length()

        def cylinder(x, y, z):  # in place where it can: the same operations, fewer arrays
            radial = x * x
            radial += y * y
            np.sqrt(radial, out=radial)
            radial -= radius
            axial = np.abs(z)
            axial -= half_length
            inside = np.maximum(radial, axial)
            np.minimum(inside, 0.0, out=inside)
            outside = np.maximum(radial, 0.0, out=radial)
            outside *= outside
            np.maximum(axial, 0.0, out=axial)
            axial *= axial
            outside += axial
            np.sqrt(outside, out=outside)
            inside += outside
            return inside
        return cylinder
    if isinstance(shape, Box):
        half_x, half_y, half_z = 0.5 * shape.width(), 0.5 * shape.depth(), 0.5 * shape.height()

        def box(x, y, z):  # in place where it can: the same operations, fewer arrays
            qx, qy, qz = np.abs(x), np.abs(y), np.abs(z)
            qx -= half_x
            qy -= half_y
            qz -= half_z
            inside = np.maximum(qx, qy)
            np.maximum(inside, qz, out=inside)
            np.minimum(inside, 0.0, out=inside)
            for q in (qx, qy, qz):
                np.maximum(q, 0.0, out=q)
                q *= q
            qx += qy
            qx += qz
            np.sqrt(qx, out=qx)
            qx += inside
            return qx
        return box
    raise ValueError(f"target refinement knows spheres, cylinders and boxes, not {type(shape).__name__}")


@cache
def object_sdf(object_name: str):
    """The signed distance function of the collision shape of ``models/sdf/objects/<name>.sdf``
    (``grasp.object_symmetry.object_shape``; ``_shape_sdf``: a function of the coordinate arrays x, y, z)."""
    return _shape_sdf(object_shape(object_name))


def finger_points(keypoints: np.ndarray, finger_radius: float = DEFAULT_PALM.finger_radius) -> np.ndarray:
    """Points (M, 3) along the bones' axes; capsules of radius ``finger_radius`` around them
    model the hand (the thumb's last bone stops ``finger_radius`` short of its tip keypoint,
    which lies on the thumb's surface; the other tips lie on their fingers' axes)."""
    keypoints = np.asarray(keypoints, dtype=float).reshape(21, 3)
    a, b = keypoints[_BONE_PARENTS], keypoints[_BONE_CHILDREN]
    a_thumb, b_thumb = a[_THUMB_BONE], b[_THUMB_BONE]
    length = np.linalg.norm(b_thumb - a_thumb)
    b[_THUMB_BONE] = a_thumb + (b_thumb - a_thumb) * max(length - finger_radius, 0.0) / max(length, 1e-9)
    return (a[:, None] + _BONE_STEPS * (b - a)[:, None]).reshape(-1, 3)


def palm_points(keypoints: np.ndarray, palm: PalmGeometry = DEFAULT_PALM, R_WP: np.ndarray | None = None) -> np.ndarray:
    """Points (_PALM_GRID**2, 3) spanning the palm (the fan from the wrist to the line of the
    index and little knuckles), ``palm.depth - palm.finger_radius`` in front of it along the
    palm normal: with the capsules' radius, the palm's surface lies ``palm.depth`` in front.
    ``R_WP``: the keypoints' ``preprocessing.palm_frame`` rotation where the caller has it."""
    keypoints = np.asarray(keypoints, dtype=float).reshape(21, 3)
    wrist = keypoints[WRIST]
    t = _spacing(1.0, _PALM_GRID)
    index, little = keypoints[KEYPOINT_INDEX["index_mcp"]], keypoints[KEYPOINT_INDEX["little_mcp"]]
    knuckles = index + np.outer(t, little - index)
    fan = wrist + t[:, None, None] * (knuckles[None, :, :] - wrist)
    normal = palm_normal(keypoints) if R_WP is None else R_WP[:, 2]
    return fan.reshape(-1, 3) + (palm.depth - palm.finger_radius) * normal


def palm_edge_points(keypoints: np.ndarray, palm: PalmGeometry = DEFAULT_PALM,
                     R_WP: np.ndarray | None = None) -> np.ndarray:
    """Points (_EDGE_COLUMNS * _EDGE_ROWS, 3) ``palm.edge_radius`` under the palm's radial
    edge (``palm.edge_depth`` in front of the wrist/knuckle plane): the strip of the palm
    beside the index finger, from its knuckle ``palm.radial_extent`` radially (away from the
    little finger) and ``palm.edge_length`` back toward the wrist (``preprocessing.palm_frame``'s
    axes; ``R_WP``: its rotation where the caller has it)."""
    keypoints = np.asarray(keypoints, dtype=float).reshape(21, 3)
    R_WP = palm_frame(keypoints)[0] if R_WP is None else R_WP
    across, forward, normal = R_WP.T
    index = keypoints[KEYPOINT_INDEX["index_mcp"]]
    radial = across if across.dot(index - keypoints[KEYPOINT_INDEX["little_mcp"]]) > 0.0 else -across
    back = _spacing(palm.edge_length, _EDGE_COLUMNS)[:, None, None] * -forward
    out = _spacing(palm.radial_extent, _EDGE_ROWS)[None, :, None] * radial
    return (index + back + out).reshape(-1, 3) + (palm.edge_depth - palm.edge_radius) * normal


@cache
def _spacing(stop: float, count: int) -> np.ndarray:
    """``np.linspace(0.0, stop, count)``, read-only (made once)."""
    steps = np.linspace(0.0, stop, count)
    steps.flags.writeable = False
    return steps


def hand_model(keypoints: np.ndarray, palm: PalmGeometry = DEFAULT_PALM,
               R_WP: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The refinement's model of the receiver's hand: points (M, 3) and radii (M,), the
    hand being the union of the balls: ``finger_points`` and ``palm_points`` of radius
    ``palm.finger_radius``, ``palm_edge_points`` of radius ``palm.edge_radius`` (a
    ``palm.depth`` of 0: the fingers only; a ``palm.radial_extent`` of 0: no edge strip).
    ``R_WP``: the keypoints' ``preprocessing.palm_frame`` rotation where the caller has it."""
    parts = [(finger_points(keypoints, palm.finger_radius), palm.finger_radius)]
    if palm.depth > 0.0:
        R_WP = palm_frame(np.asarray(keypoints, dtype=float).reshape(21, 3))[0] if R_WP is None else R_WP
        parts.append((palm_points(keypoints, palm, R_WP), palm.finger_radius))
        if palm.radial_extent > 0.0:
            parts.append((palm_edge_points(keypoints, palm, R_WP), palm.edge_radius))
    return (np.concatenate([points for points, _ in parts]),
            np.concatenate([np.full(len(points), radius) for points, radius in parts]))


def _shifted_clearances(p_TP: np.ndarray, shifts: np.ndarray, radii: np.ndarray, sdf) -> np.ndarray:
    """The clearance (m) to the balls of ``radii`` (M,) around the hand points ``p_TP`` (M, 3,
    in T) of the object at T moved by each of ``shifts`` (K, 3, in T): (K,). The object
    frame's points are p_TP - shift, evaluated a chunk of shifts at a time, on the points
    that can be nearest: a signed distance changes by at most the shift's length, so a
    point farther than 2 * the longest shift (plus ``_PRUNE_SLACK``) beyond the nearest
    one at no shift is never the nearest (the same minimum, exactly, with fewer points)."""
    p_TP, radii = _nearest_candidates(p_TP, radii, sdf, shifts)
    clearances = np.empty(len(shifts))
    chunk = max(_CHUNK_POINTS // len(p_TP), 1)
    for start in range(0, len(shifts), chunk):
        moves = shifts[start:start + chunk]
        x, y, z = (p_TP[:, axis] - moves[:, axis, None] for axis in range(3))
        clearances[start:start + chunk] = (sdf(x, y, z) - radii).min(axis=1)
    return clearances


def _nearest_candidates(p_TP: np.ndarray, radii: np.ndarray, sdf, shifts: np.ndarray):
    """(points, radii): those of ``p_TP``, ``radii`` that can be the nearest to the object
    moved by any of ``shifts`` (``_shifted_clearances``' bound)."""
    unshifted = sdf(*p_TP.T) - radii
    longest = float(np.sqrt(np.einsum("ij,ij->i", shifts, shifts).max())) if len(shifts) else 0.0
    keep = unshifted <= unshifted.min() + 2.0 * longest + _PRUNE_SLACK
    return p_TP[keep], radii[keep]


class _BlockedClearances:
    """``_shifted_clearances`` of ``shifts``, block by block on demand (``blocks``,
    ``_shift_blocks``): its bound first about no shift, then per block (whose shifts lie within
    r of their centre c) the points within 2 r of the nearest at c, each shift evaluated on its
    block's points only (the same minima, exactly). ``low``, ``high`` (B,): bounds on the
    clearances of each block's shifts (the clearance at c, +- r: a shift of length d changes a
    signed distance by at most d); ``evaluate(blocks)`` sets ``values`` (K,) of those blocks'
    shifts (NaN where not evaluated)."""

    def __init__(self, p_TP: np.ndarray, shifts: np.ndarray, radii: np.ndarray, sdf, blocks: _Blocks):
        self._p_TP, self._radii = _nearest_candidates(p_TP, radii, sdf, shifts)
        self._sdf, self._blocks, self._ordered = sdf, blocks, shifts[blocks.order]
        centres = blocks.centres
        at_centres = sdf(*(self._p_TP[:, axis] - centres[:, axis, None] for axis in range(3))) - self._radii
        nearest = at_centres.min(axis=1)  # (blocks,)
        keep = at_centres <= (nearest + 2.0 * blocks.radii + _PRUNE_SLACK)[:, None]
        self._kept_blocks, self._kept_points = np.nonzero(keep)  # block by block
        self._per_block = np.bincount(self._kept_blocks, minlength=len(centres))
        self._first = np.cumsum(self._per_block) - self._per_block  # each block's first entry in kept_points
        self._sizes = np.diff(np.append(blocks.starts, len(shifts)))
        self.low = nearest - blocks.radii - _PRUNE_SLACK
        self.high = nearest + blocks.radii + _PRUNE_SLACK
        self.values = np.full(len(shifts), np.nan)

    def evaluate(self, chosen: np.ndarray) -> None:
        """The clearances of the shifts of the blocks ``chosen`` (indices) into ``values``."""
        blocks, sizes = self._blocks, self._sizes[chosen]
        block = np.repeat(chosen, sizes)  # each chosen shift's block
        ends = np.cumsum(sizes)
        places = np.repeat(blocks.starts[chosen] - (ends - sizes), sizes) + np.arange(ends[-1])  # in the order
        per_shift = self._per_block[block]
        segments = np.cumsum(per_shift) - per_shift  # each chosen shift's first pair
        pairs = self._kept_points[np.repeat(self._first[block] - segments, per_shift)
                                  + np.arange(segments[-1] + per_shift[-1])]
        values = self._sdf(*(self._p_TP[pairs, axis] - np.repeat(self._ordered[places, axis], per_shift)
                             for axis in range(3))) - self._radii[pairs]
        self.values[blocks.order[places]] = np.minimum.reduceat(values, segments)


@dataclass(frozen=True)
class _Blocks:
    """Shifts grouped for ``_shifted_clearances``: ``order`` (K,) the shifts block by block,
    ``starts`` (B,) each block's first place in it, ``centres`` (B, 3) and ``radii`` (B,) the
    smallest ball about the mean of each block's shifts holding them."""

    order: np.ndarray
    starts: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    block_of: np.ndarray


def _clearance(X_WO: RigidTransform, p_WP: np.ndarray, radii: np.ndarray, sdf) -> float:
    x, y, z = X_WO.inverse().multiply(p_WP.T)  # the points in the object frame, a row per coordinate
    return float((sdf(x, y, z) - radii).min())


def keypoint_clearance(X_WO: RigidTransform, keypoints: np.ndarray, object_name: str,
                       palm: PalmGeometry = DEFAULT_PALM) -> float:
    """The smallest distance (m) between the object at X_WO and the keypoints' hand model
    (``hand_model`` with ``palm``); negative where they overlap."""
    return _clearance(X_WO, *hand_model(keypoints, palm), object_sdf(object_name))


@cache
def _shifts(u: tuple[float, float, float], max_shift: float, lateral_reach: float) -> np.ndarray:
    """Candidate moves (N, 3) in T, nearest first, read-only: back along ``u`` by
    0..max_shift and across it by up to ``lateral_reach`` on each of two axes normal to
    ``u``, on grids of ``STEP`` and ``LATERAL_STEP`` (ties: the least sideways first)."""
    u = np.asarray(u)
    v = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    v /= np.linalg.norm(v)
    w = np.cross(u, v)
    back = np.arange(0.0, max_shift + 0.5 * STEP, STEP)
    across = np.arange(-lateral_reach, lateral_reach + 0.5 * LATERAL_STEP, LATERAL_STEP)
    s, a, b = (grid.ravel() for grid in np.meshgrid(back, across, across, indexing="ij"))
    shifts = s[:, None] * u + a[:, None] * v + b[:, None] * w
    order = np.lexsort((np.hypot(a, b), np.round(np.linalg.norm(shifts, axis=1) / STEP, 6)))
    shifts = shifts[order]
    shifts.flags.writeable = False
    return shifts


@cache
def _shift_blocks(u: tuple[float, float, float], max_shift: float, lateral_reach: float) -> _Blocks:
    """``_shifts(u, max_shift, lateral_reach)`` in blocks: the shifts in each cell of a grid of ``_BLOCK_CELL``."""
    shifts = _shifts(u, max_shift, lateral_reach)
    cells = np.floor(shifts / _BLOCK_CELL).astype(int)
    cells -= cells.min(axis=0)
    key = (cells[:, 0] * (cells[:, 1].max() + 1) + cells[:, 1]) * (cells[:, 2].max() + 1) + cells[:, 2]
    order = np.argsort(key, kind="stable")
    starts = np.flatnonzero(np.diff(key[order], prepend=-1))
    sizes = np.diff(np.append(starts, len(order)))
    centres = np.add.reduceat(shifts[order], starts, axis=0) / sizes[:, None]
    offsets = shifts[order] - np.repeat(centres, sizes, axis=0)
    radii = np.sqrt(np.maximum.reduceat(np.einsum("ij,ij->i", offsets, offsets), starts))
    block_of = np.empty(len(order), dtype=int)
    block_of[order] = np.repeat(np.arange(len(starts)), sizes)
    return _Blocks(order, starts, centres, radii, block_of)


def clear_of_fingers(X_WT: RigidTransform, keypoints, topology: str | Topology, margin: float = DEFAULT_MARGIN,
                     max_shift: float = DEFAULT_MAX_SHIFT, lateral_reach: float = LATERAL_REACH,
                     palm: PalmGeometry = DEFAULT_PALM, hand: tuple | None = None,
                 R_WP: np.ndarray | None = None) -> RigidTransform:
    """X_WT moved by the smallest shift (back along the object's approach direction by at
    most ``max_shift``, across it by at most ``lateral_reach``, m) after which the object
    clears the keypoints' hand model (``hand_model`` with ``palm``; ``hand``: that model
    where the caller has it) by ``margin`` (m); see the module docstring."""
    object_name = get_topology(topology).object_name
    (p_WP, radii), sdf = hand or hand_model(keypoints, palm), object_sdf(object_name)
    if _clearance(X_WT, p_WP, radii, sdf) >= margin:
        return X_WT
    shifts = _shifts(tuple(approach_direction(object_name)), max_shift, lateral_reach)
    p_TP = X_WT.inverse().multiply(p_WP.T).T
    best, best_clearance = shifts[0], -np.inf
    for chunk in np.array_split(shifts, max(len(shifts) // _CHUNK, 1)):
        clearances = _shifted_clearances(p_TP, chunk, radii, sdf)
        clear = np.flatnonzero(clearances >= margin)
        if clear.size:
            return X_WT @ RigidTransform(chunk[clear[0]])
        if clearances.max() > best_clearance:
            best, best_clearance = chunk[clearances.argmax()], clearances.max()
    return X_WT @ RigidTransform(best)


def palm_gap(X_WO: RigidTransform, keypoints, object_name: str, palm: PalmGeometry = DEFAULT_PALM) -> float:
    """The distance (m) between the object at X_WO and the keypoints' palm (``palm_points``,
    balls of ``palm.finger_radius``); negative where they overlap."""
    points = palm_points(np.asarray(keypoints, dtype=float).reshape(21, 3), palm)
    return _clearance(X_WO, points, np.full(len(points), palm.finger_radius), object_sdf(object_name))


def seat_in_palm(X_WT: RigidTransform, keypoints, topology: str | Topology, gap: float, margin: float = SEAT_MARGIN,
                 depth: float = SEAT_DEPTH, lateral_reach: float = LATERAL_REACH, max_tilt: float = 0.0,
                 palm: PalmGeometry = DEFAULT_PALM, hand: tuple | None = None,
                 R_WP: np.ndarray | None = None) -> RigidTransform:
    """X_WT moved toward the palm (forward along the approach by at most ``depth``, across
    it by at most ``lateral_reach``, m) to the candidate whose ``palm_gap`` is the smallest
    (to ``STEP``; the nearest such move) not below ``gap``, among those that clear the hand
    model by ``margin``; X_WT itself where its palm gap is at most ``gap`` or no candidate
    is nearer the palm. With ``max_tilt`` (rad) the target may also turn about the palm
    normal (through its origin) by up to that, in steps of ``TILT_STEP``: the smallest turn
    whose seat reaches ``gap`` (to ``STEP``), else the turn whose seat comes nearest the
    palm (the smaller turn on a tie). ``hand``, ``R_WP``: the keypoints' ``hand_model`` with
    ``palm`` and ``preprocessing.palm_frame`` rotation where the caller has them. See the
    module docstring."""
    keypoints = np.asarray(keypoints, dtype=float).reshape(21, 3)
    object_name = get_topology(topology).object_name
    R_WP = palm_frame(keypoints)[0] if R_WP is None else R_WP
    sdf, palm_balls = object_sdf(object_name), palm_points(keypoints, palm, R_WP)
    palm_radii = np.full(len(palm_balls), palm.finger_radius)
    now = _clearance(X_WT, palm_balls, palm_radii, sdf)  # palm_gap, on the palm points built once
    if now <= gap:
        return X_WT
    hand = hand or hand_model(keypoints, palm, R_WP)
    forward = tuple(-approach_direction(object_name))
    shifts, blocks = _shifts(forward, depth, lateral_reach), _shift_blocks(forward, depth, lateral_reach)
    normal = R_WP[:, 2]  # the palm normal
    best = None  # (seated pose, its gap in STEPs)
    for tilt in _tilts(max_tilt):
        X_WTilted = RigidTransform(RotationMatrix(AngleAxis(tilt, normal)) @ X_WT.rotation(), X_WT.translation())
        seat = _nearest_seat(X_WTilted, hand, (palm_balls, palm_radii), sdf, shifts, blocks, gap, margin)
        if seat is None:
            continue
        X_WS, seat_gap = seat
        if seat_gap < gap + STEP:
            return X_WS
        if best is None or round(seat_gap / STEP) < best[1]:
            best = (X_WS, round(seat_gap / STEP))
    return X_WT if best is None else best[0]


def _tilts(max_tilt: float) -> np.ndarray:
    """0, then +-TILT_STEP, +-2 TILT_STEP, ... up to ``max_tilt`` (rad): the smallest turns first."""
    steps = np.arange(TILT_STEP, max_tilt + 1e-9, TILT_STEP)
    return np.concatenate([[0.0], np.column_stack([steps, -steps]).ravel()])


def _nearest_seat(X_WT: RigidTransform, hand, palm, sdf, shifts: np.ndarray, blocks: _Blocks, gap: float,
                  margin: float) -> tuple[RigidTransform, float] | None:
    """(X_WT moved by the shift whose palm gap is the smallest not below ``gap`` and nearer
    than X_WT's, among those clearing ``hand`` (points, radii) by ``margin``; its gap), or
    None when no shift comes nearer the palm."""
    (p_WP, radii), (p_WPalm, palm_radii) = hand, palm
    X_TW = X_WT.inverse()
    p_TP, p_TPalm = X_TW.multiply(p_WP.T).T, X_TW.multiply(p_WPalm.T).T
    gaps = _BlockedClearances(p_TPalm, shifts, palm_radii, sdf, blocks)
    gaps.evaluate(blocks.block_of[:1])  # shifts[0] is no move
    now = gaps.values[0]
    # the blocks that may hold a shift of a gap in [gap, now), by their lowest possible gap; evaluated
    # in that order, as far as the lowest level found so far needs: every shift of it is then known
    possible = np.flatnonzero((gaps.high >= gap) & (gaps.low < now))
    by_low = possible[np.argsort(gaps.low[possible], kind="stable")]
    lows, evaluated, tried = gaps.low[by_low], 0, set()
    while True:
        nearer = np.flatnonzero((gaps.values >= gap) & (gaps.values < now))  # NaN: not evaluated
        levels = np.round(gaps.values[nearer] / STEP)
        untried = levels[~np.isin(levels, list(tried))]
        if len(untried):
            level = untried.min()  # nearest the palm first; the hand's clearance only where needed
            reach = evaluated + int(np.searchsorted(lows[evaluated:], (level + 0.5) * STEP + _PRUNE_SLACK, "right"))
        elif evaluated < len(by_low):  # none yet: the next blocks, a level's worth
            reach = evaluated + int(np.searchsorted(lows[evaluated:], lows[evaluated] + STEP, "right"))
        else:
            return None
        if reach > evaluated:
            gaps.evaluate(by_low[evaluated:reach])
            evaluated = reach
            continue
        at = nearer[levels == level]  # in the order of ``shifts``: the nearest move first
        clear = _shifted_clearances(p_TP, shifts[at], radii, sdf) >= margin
        if clear.any():
            k = at[np.argmax(clear)]
            return X_WT @ RigidTransform(shifts[k]), float(gaps.values[k])
        tried.add(level)


def refined_object_pose(keypoints, topology: str | Topology, lateral_reach: float = LATERAL_REACH,
                        receiver: Receiver | None = None) -> RigidTransform:
    """The target of a hand (21, 3) and a topology (a code or a record) in ``receiver``'s hand (None:
    the default receiver): paper eq. 1 / the "wt" rule (``pose_estimation.estimate_object_pose``),
    moved by the receiver's ``offset_T`` of the topology (``Receiver.target_fit``), then
    ``clear_of_fingers`` (with ``lateral_reach`` and the receiver's ``palm``), then, where the fit
    has a ``seat_gap``, ``seat_in_palm`` (turning by up to its ``seat_tilt_deg``)."""
    keypoints = np.asarray(keypoints, dtype=float).reshape(21, 3)
    receiver = get_receiver(DEFAULT_RECEIVER) if receiver is None else receiver
    record, fit, palm = get_topology(topology), receiver.target_fit(topology), receiver.palm
    X_WT = estimate_object_pose(keypoints, record) @ RigidTransform(np.asarray(fit.offset_T, dtype=float))
    R_WP = palm_frame(keypoints)[0]
    hand = hand_model(keypoints, palm, R_WP)
    X_WT = clear_of_fingers(X_WT, keypoints, record, lateral_reach=lateral_reach, palm=palm, hand=hand)
    if fit.seat_gap is None:
        return X_WT
    return seat_in_palm(X_WT, keypoints, record, fit.seat_gap, lateral_reach=lateral_reach,
                        max_tilt=np.deg2rad(fit.seat_tilt_deg), palm=palm, hand=hand, R_WP=R_WP)
