"""The target pose X_WT of an episode: always estimated from the receiver's keypoints; and for a
receiver who changes grasp, the posture that leaves the held object room (``opened_posture``) and
the way in to its new target (``way_in_offset``)."""

from __future__ import annotations

import itertools
from contextlib import contextmanager

import numpy as np
from pydrake.math import RigidTransform

from handover_drake.grasp.target_refinement import refined_object_pose
from handover_drake.hand.topologies import receiving
from handover_drake.station.contacts import object_clearance

TARGET_SOURCES = ("keypoints", "station")
# m: the room a hand that changed grasp leaves the held object at its new target (opened_posture):
# the room every static training receiver keeps (receiver_clearance in rl/shipped*/config.yml)
REGRASP_ROOM = 0.002
REGRASP_OPENING_STEPS = 10  # the shares of the way to the open end that opened_posture tries
# way_in's candidate directions (world): the 17 axis and diagonal directions with no component away from
# the robot (it stands at -x), the robot's side first
WAY_IN_DIRECTIONS = tuple(np.array(d) / np.linalg.norm(d) for d in itertools.product((-1.0, 0.0), (0.0, -1.0, 1.0),
                                                                                      (0.0, -1.0, 1.0)) if any(d))
WAY_IN_POINTS = 5  # the points along the way in at which way_in measures the held object's clearance


def receiver_target(station, station_context, topology: str, source: str,
                    object_name: str | None = None) -> RigidTransform:
    """X_WT from the station's ``receiver.keypoints`` in ``station_context``.

    ``source`` "station": the station's own chain (keypoints -> topology classifier ->
    object pose estimator, ``target.X_WT`` output; needs a scenario with
    ``target_from_keypoints: true``). "keypoints": the same estimate
    (``grasp.target_refinement.refined_object_pose``: eq. 1, moved out of the hand)
    on the same keypoints with the episode's true ``topology`` (a perfect classifier:
    trains the controller without the classifier's errors) and the station's receiver
    hand (its palm and target fits), for the object model ``object_name`` in that grasp
    (``hand.topologies.receiving``; None: the topology's own object; a receiver who changed
    grasp is handed the object the robot holds; the "station" chain's estimate is its own
    classified topology's). Never the object's ground-truth pose.
    """
    if source not in TARGET_SOURCES:
        raise ValueError(f"unknown target source {source!r}; expected one of {TARGET_SOURCES}")
    if source == "station":
        if station.HasInputPort("target.X_WT"):
            raise ValueError("target source 'station' needs a scenario with target_from_keypoints: true")
        return station.GetOutputPort("target.X_WT").Eval(station_context)
    keypoints = station.receiver_keypoints(station_context)
    record = topology if object_name is None else receiving(topology, object_name)
    return refined_object_pose(keypoints, record, receiver=station.handles.receiver_hand)


def target_of_hand_at(station, station_context, topology: str, X_WHand: RigidTransform) -> RigidTransform:
    """X_WT of the receiver's hand moved to ``X_WHand`` (its joints as in ``station_context``):
    the ``keypoints`` target of the hand at the station's waiting pose, carried rigidly with it.
    The ground truth a moving hand's camera estimate is measured against."""
    X_WWait = station.scenario.X_WHand.GetDeterministicValue()
    return X_WHand @ X_WWait.inverse() @ receiver_target(station, station_context, topology, "keypoints")


def opened_posture(station, station_context, topology: str, waiting, closed, source: str, object_name: str,
                   margin: float = REGRASP_ROOM, steps: int = REGRASP_OPENING_STEPS) -> np.ndarray:
    """``topology``'s ``waiting`` posture opened until the object ``object_name`` at its target
    (``receiver_target`` of the opened hand, ``source``) clears the hand by ``margin`` (m,
    ``station.contacts.object_clearance``): each joint moved from ``waiting`` toward its limit on
    the side away from ``closed`` (the open end), the share s = 0, 1/``steps``, ..., 1 of the way,
    the first s that clears. Where none does, the joints that the closing leaves where they wait
    (the thumb's opposition, the fingers' spread: no side is the open one) go along too, toward
    their lower limits, else their upper ones, the first s that clears; the posture of most room
    where none does. For the hand at its waiting pose (where the keypoints put it); its joints in
    ``station_context`` are left as they were."""
    receiver = station.handles.receiver_hand
    waiting, closed = np.asarray(waiting, dtype=float), np.asarray(closed, dtype=float)
    still = closed == waiting
    opening = np.where(closed > waiting, receiver.lower, np.where(closed < waiting, receiver.upper, waiting))
    open_ends = (opening, np.where(still, receiver.lower, opening), np.where(still, receiver.upper, opening))
    best, best_clearance = waiting, -np.inf
    with _posed_receiver(station, station_context) as pose:
        for end, open_end in enumerate(open_ends):
            for share in np.linspace(0.0, 1.0, steps + 1)[1 if end else 0:]:
                q = waiting + share * (open_end - waiting)
                pose(q)
                X_WT = receiver_target(station, station_context, topology, source, object_name)
                clearance = object_clearance(station, station_context, X_WT)
                if clearance >= margin:
                    return q
                if clearance > best_clearance:
                    best, best_clearance = q, clearance
    return best


def way_in_offset(station, station_context, topology: str, posture, source: str, object_name: str,
                  distance: float) -> np.ndarray:
    """The offset (3, m, world) ``distance`` back from the target of ``topology`` for the object
    ``object_name`` (``receiver_target``, ``source``) of the hand in ``posture`` at which the held
    object, turned to the target's orientation, comes in along the clearest straight way: of
    ``WAY_IN_DIRECTIONS``, the one whose least clearance to the hand
    (``station.contacts.object_clearance``) at ``WAY_IN_POINTS`` points from the offset toward the
    target (the target itself excluded) is largest, the first of equals. For the hand at its
    waiting pose (a moving hand translates only: the offset holds wherever it is); its joints in
    ``station_context`` are left as they were."""
    if distance <= 0:
        raise ValueError(f"way_in needs a positive distance, got {distance}")
    with _posed_receiver(station, station_context) as pose:
        pose(np.asarray(posture, dtype=float))
        X_WT = receiver_target(station, station_context, topology, source, object_name)
        shares = np.linspace(1.0, 0.0, WAY_IN_POINTS, endpoint=False)
        least = [min(object_clearance(station, station_context, RigidTransform(
            X_WT.rotation(), X_WT.translation() + share * distance * direction)) for share in shares)
            for direction in WAY_IN_DIRECTIONS]
    return distance * WAY_IN_DIRECTIONS[int(np.argmax(least))]


@contextmanager
def _posed_receiver(station, station_context):
    """Yields ``pose(q)``, which sets the receiver's joints to ``q`` in ``station_context``; puts
    them back as they were on leaving."""
    receiver, plant = station.handles.receiver_hand, station.plant()
    plant_context = station.GetMutableSubsystemContext(plant, station_context)
    positions = plant.GetPositions(plant_context, station.handles.receiver)
    try:
        yield lambda q: receiver.set_posture(plant, plant_context, station.handles.receiver, q)
    finally:
        plant.SetPositions(plant_context, station.handles.receiver, positions)
