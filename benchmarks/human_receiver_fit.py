"""Fitting the human receiver's waiting shapes and target fits, one topology at a time, on validation persons.

    python benchmarks/human_receiver_fit.py [--topologies wh wp] [--variants 3] [--candidates 12]

For each topology the grid of waiting shapes (``human_right.waiting_posture``: finger openness, thumb azimuth
and elevation turn) times target offsets (``TargetFit.offset_T``: a grid in T, whose x is the palm normal and
z the object's axis; the refinement then clears the fingers) is filtered by cheap checks: the shipped grasp
classifier reads the template as the topology and >= ``--read-share`` of 30 persons' variants too
(``receiver_postures.read_share``), and the object, on its way in (``PRE_APPROACH_DISTANCE`` along
``approach_from_T`` to the refined target), keeps more than ``--way-in-margin`` (0 mm) from the hand's
collision shapes at every 2 mm. Each survivor's closed posture is made as the SVH's were: each finger (its
joints but the abduction) moves from the waiting posture along the way to the grasp's closed posture
(``human_right.GRASP_CLOSED_POSTURES``, up to ``CLOSING_REACH`` times as far) until it first touches the
object at its target, then ``--squeeze`` (0.3 rad) further (to the grasp's closed posture where it never touches); the
thumb must touch. The survivors, the nearest the grasp first (the least openness + turn / 100 deg + offset /
20 mm), run the scripted handover (scenario ``hydroelastic``) on the template and ``--variants`` validation
persons (habits of ``FIT_SEED``); the first whose template and all persons but at most one hold untouched is
the topology's fit. ``--offsets palm`` seats the object against the palm instead of offsetting eq. 1's pose on a
grid: per shape (a wider thumb grid, ``PALM_THUMB_TURNS_DEG``: the thumb turned out of the palm's front), the
object's centre at the first of ``palm_seats`` (a grid in base_link: x across the palm, y out of it, z toward the
fingers; the nearest the palm first) that keeps ``SEAT_ROOM_M`` from the hand there and has a way in; its target fit
is that point's offset from eq. 1's pose. Prints, per topology, the candidates tried and the chosen shape, fit and
closed posture (what ``hand/receivers/human_right.py`` holds: WAITING_SHAPES, TARGET_FITS, FITTED_CLOSED_POSTURES);
the last line is a summary.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from pydrake.geometry import Cylinder, Sphere  # noqa: E402
from pydrake.math import RigidTransform  # noqa: E402

from receiver_postures import PostureRoom, read_share  # noqa: E402

from handover_drake.grasp.classifier import GraspClassifier  # noqa: E402
from handover_drake.grasp.object_symmetry import object_shape  # noqa: E402
from handover_drake.grasp.pose_estimation import estimate_object_pose  # noqa: E402
from handover_drake.grasp.target_refinement import approach_direction, refined_object_pose  # noqa: E402
from handover_drake.hand.receivers import GraspHabit, TargetFit, get_receiver  # noqa: E402
from handover_drake.hand.receivers.human_right import GRASP_CLOSED_POSTURES, waiting_posture  # noqa: E402
from handover_drake.hand.topologies import TOPOLOGIES, get_topology  # noqa: E402
from handover_drake.station.builder import MakeHandoverStation  # noqa: E402
from handover_drake.station.scenario import LoadScenario  # noqa: E402
from handover_drake.trials.outcome import Status  # noqa: E402
from handover_drake.trials.scripted_handover import run_scripted_handover  # noqa: E402
from handover_drake.tuning import PRE_APPROACH_DISTANCE  # noqa: E402

FIT_SEED = 4100  # the validation persons of the fit (never a trial seed: habits only)
OPENNESS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)
THUMB_AZIMUTH_TURNS_DEG = (0.0, -10.0, -20.0, -30.0)
THUMB_ELEVATION_TURNS_DEG = (-10.0, 0.0, 10.0, 20.0)
# Target offsets in T, per grid: x along the palm normal (< 0: into the hand, then cleared), z along the axis.
OFFSET_GRIDS: dict[str, tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]] = {
    "narrow": ((0.0, -0.02), (0.0, -0.008, 0.008, -0.02, 0.02), (0.0, -0.01, 0.01)),
    # out along the palm normal too and further across, for the wraps whose object sits off eq. 1's point
    "wide": ((0.0, -0.02, 0.01, 0.02, 0.03), (0.0, -0.01, 0.01, -0.02, 0.02, -0.03, 0.03, -0.04), (0.0,)),
}
# --offsets palm: the thumb's azimuth and elevation turns (deg), and the object's centre against the palm, in base_link
# (m; x across the palm, y out of it: the palm's half thickness, the object's radius and a few mm; z toward the
# fingers).
PALM_THUMB_TURNS_DEG = ((20.0, 10.0, 0.0, -10.0, -20.0), (-40.0, -30.0, -20.0, -10.0, 0.0))
PALM_SEAT_OUT_M = (0.002, 0.007, 0.012, 0.017, 0.022)  # out of the palm beyond touching it
PALM_SEAT_ALONG_M = (0.06, 0.075, 0.09, 0.105)
PALM_SEAT_ACROSS_M = (-0.02, 0.0, 0.02)
SEAT_ROOM_M = 0.002  # the least distance from the seated object to the hand
APPROACH_STEP_M = 0.002
SQUEEZE_RAD = 0.3  # the default squeeze past first contact, as the SVH's templates were made
CLOSING_REACH = 2.0
CLOSING_STEPS = 40
FINGERS = ("thumb", "index", "middle", "ring", "little")


def finger_joints(receiver, finger: str) -> list[int]:
    """The indices of ``finger``'s joints in the receiver's actuated vector, its abduction aside."""
    return [i for i, name in enumerate(receiver.actuated_joints)
            if name.startswith(finger + "_") and not name.endswith("abduction")]


def link_distances(room: PostureRoom, q: np.ndarray, X_WO) -> dict[str, float]:
    """The least signed distance (m) from the object at ``X_WO`` to each finger of the hand in posture ``q``."""
    room.receiver.set_posture(room.plant, room.plant_context, room.hand, q)
    room.plant.SetFreeBodyPose(room.plant_context, room.body, X_WO)
    inspector = room.scene_graph.model_inspector()
    query = room.plant.get_geometry_query_input_port().Eval(room.plant_context)
    out = dict.fromkeys(FINGERS, np.inf)
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(0.5):
        names = [inspector.GetName(pair.id_A), inspector.GetName(pair.id_B)]
        (part,) = [n.split("::")[-1] for n in names if n.startswith(room.receiver.model_name)]
        finger = part.split("_")[0]
        if finger in out:
            out[finger] = min(out[finger], pair.distance)
    return out


def closed_posture(room: PostureRoom, q: np.ndarray, X_WO, squeeze: float = SQUEEZE_RAD) -> tuple[np.ndarray, list[str]]:
    """The closed posture of waiting posture ``q`` around the object at ``X_WO`` (module docstring; ``squeeze`` rad
    past first contact) and the fingers that touch it."""
    receiver = room.receiver
    spec = GRASP_CLOSED_POSTURES[room.code]
    closed, touching = q.copy(), []
    for finger in FINGERS:
        joints = finger_joints(receiver, finger)
        direction = spec[joints] - q[joints]
        step = squeeze / max(np.abs(direction).max(), 1e-9)  # the path's fraction that moves squeeze
        for s in np.linspace(0.0, CLOSING_REACH, CLOSING_STEPS + 1):
            trial = q.copy()
            trial[joints] = q[joints] + s * direction
            trial = np.clip(trial, receiver.lower, receiver.upper)
            if link_distances(room, trial, X_WO)[finger] <= 0.0:
                closed[joints] = q[joints] + (s + step) * direction
                touching.append(finger)
                break
        else:
            closed[joints] = spec[joints]
    return np.clip(closed, receiver.lower, receiver.upper), touching


def candidates(code: str, offsets: str = "narrow"):
    """(shape, fit) pairs of ``code`` with the target offsets of ``OFFSET_GRIDS[offsets]``, nearest the grasp first."""
    pairs = [((o, (az, el)), TargetFit(offset_T=offset))
             for o, az, el, offset in itertools.product(
                 OPENNESS, THUMB_AZIMUTH_TURNS_DEG, THUMB_ELEVATION_TURNS_DEG,
                 itertools.product(*OFFSET_GRIDS[offsets]))]
    return sorted(pairs, key=lambda p: p[0][0] + (abs(p[0][1][0]) + abs(p[0][1][1])) / 100
                  + np.linalg.norm(p[1].offset_T) / 0.02)


def palm_candidates(code: str):
    """(shape, None) pairs of ``code`` for ``--offsets palm`` (the fit is found per shape: ``palm_seat``), nearest
    the grasp first."""
    shapes = [(o, (az, el)) for o, az, el in itertools.product(OPENNESS, *PALM_THUMB_TURNS_DEG)]
    return [(shape, None) for shape in sorted(shapes, key=lambda p: p[0] + (abs(p[1][0]) + abs(p[1][1])) / 100)]


def palm_seats(room: PostureRoom) -> list[np.ndarray]:
    """The object's centres of ``--offsets palm`` (base_link, m) for ``room``'s object and hand, the nearest the
    palm first."""
    out = room.receiver.palm.depth + object_radius(room)
    return [np.array([x, out + y, z]) for y, z, x in
            itertools.product(PALM_SEAT_OUT_M, PALM_SEAT_ALONG_M, PALM_SEAT_ACROSS_M)]


def object_radius(room: PostureRoom) -> float:
    """The radius (m) of ``room``'s object, a cylinder or a sphere (ValueError for another shape)."""
    shape = object_shape(get_topology(room.code).object_name)
    if not isinstance(shape, (Cylinder, Sphere)):
        raise ValueError(f"--offsets palm seats cylinders and spheres; {room.code}'s object is a "
                         f"{type(shape).__name__}")
    return shape.radius()


def palm_seat(room: PostureRoom, q: np.ndarray) -> TargetFit | None:
    """The target fit that seats ``room``'s object against the palm of the hand in posture ``q``: the offset (in T) from
    eq. 1's pose to the first of ``palm_seats`` that keeps ``SEAT_ROOM_M`` from the hand and has a way in (None: none
    does)."""
    room.receiver.set_posture(room.plant, room.plant_context, room.hand, q)
    X_WE = estimate_object_pose(room.receiver.keypoints(room.plant, room.plant_context, room.hand),
                                get_topology(room.code))
    for p_W in palm_seats(room):
        X_WO = RigidTransform(X_WE.rotation(), p_W)
        if room.distances(q, X_WO)["hand"] >= SEAT_ROOM_M and way_in_room(room, q, X_WO) > 0.0:
            offset_T = X_WE.rotation().inverse() @ (p_W - X_WE.translation())
            return TargetFit(offset_T=tuple(float(v) for v in np.round(offset_T, 4)))
    return None


def way_in_room(room: PostureRoom, q: np.ndarray, X_WO=None) -> float:
    """The least distance (m) from the object to the hand in posture ``q`` along its way in to ``X_WO`` (None: the
    refined target of ``q``)."""
    target = room.target(q) if X_WO is None else X_WO
    u = approach_direction(get_topology(room.code).object_name)
    least = np.inf
    for s in np.arange(0.0, PRE_APPROACH_DISTANCE + 1e-9, APPROACH_STEP_M):
        least = min(least, room.distances(q, target @ RigidTransform(s * u))["hand"])
        if least <= 0.0:
            break
    return least


def scripted_holds(receiver, code: str, q: np.ndarray, closed: np.ndarray, variants: int) -> list[str]:
    """The scripted handover's statuses on the template (``q``, ``closed``), then on ``variants`` persons'
    variants of it (none where the template fails)."""
    rng = np.random.default_rng(FIT_SEED)
    shifts = [np.zeros(receiver.num_actuated)]
    for _ in range(variants):
        habit = GraspHabit.sample(rng)
        shifts.append(receiver.habit_offsets(habit) + rng.normal(0.0, habit.noise_std, receiver.num_actuated))
    statuses = []
    for shift in shifts:
        waiting = np.clip(q + shift, receiver.lower, receiver.upper)
        scenario = LoadScenario(scenario_name="hydroelastic").replace(
            receiver=receiver.name, topology=code, receiver_posture=[float(v) for v in waiting])
        station = MakeHandoverStation(scenario)
        keypoints = station.receiver_keypoints(station.CreateDefaultContext())
        X_WT = refined_object_pose(keypoints, code, receiver=receiver)
        outcome = run_scripted_handover(station, np.clip(closed + shift, receiver.lower, receiver.upper), X_WT=X_WT)
        statuses.append(outcome.status.name)
        if statuses[0] != "SUCCESS" or statuses.count("SUCCESS") < len(statuses) - 1:
            break
    return statuses


def fit_topology(code: str, classify, share: float, variants: int, tries: int, screened: int | None = None,
                 way_in_margin: float = 0.0, offsets: str = "narrow", squeeze: float = SQUEEZE_RAD,
                 least_fingers: int = 0):
    """(shape, fit, closed posture) of the first candidate of ``code`` (target offsets of the grid ``offsets``,
    fingers closed ``squeeze`` rad past first contact) that passes every check (None: none of ``tries`` scripted
    ones, or of the first ``screened`` candidates; None: all; the thumb and ``least_fingers`` fingers must touch)."""
    human = get_receiver("human_right")
    room = PostureRoom(human.name, code)
    kinematics = human.kinematics()
    tried, read_cache = 0, {}
    for shape, fit in (palm_candidates(code) if offsets == "palm" else candidates(code, offsets))[:screened]:
        q = waiting_posture(code, *shape)
        if shape not in read_cache:
            read_cache[shape] = classify(kinematics.keypoints(q)[None])[0][0] == code and \
                read_share(human, q, code, classify) >= share
        if not read_cache[shape]:
            continue
        if fit is None:
            room.receiver = human
            fit = palm_seat(room, q)
            if fit is None:
                continue
        room.receiver = dataclasses.replace(human, target_fits={**human.target_fits, code: fit})
        clearance = way_in_room(room, q)
        if clearance <= way_in_margin:
            continue
        closed, touching = closed_posture(room, q, room.target(q), squeeze)
        if "thumb" not in touching or len(touching) <= least_fingers:
            continue
        statuses = scripted_holds(room.receiver, code, q, closed, variants)
        tried += 1
        print(f"  {code}: shape {shape} offset {tuple(round(1000 * v, 1) for v in fit.offset_T)} mm: "
              f"way in {1000 * clearance:.1f} mm, touching {touching}, scripted {statuses}", flush=True)
        if len(statuses) == variants + 1 and statuses[0] == "SUCCESS" and statuses.count("SUCCESS") >= variants:
            return shape, fit, np.round(closed, 4)
        if tried >= tries:
            return None
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--topologies", nargs="+", default=list(TOPOLOGIES), choices=TOPOLOGIES,
                        help="the topologies to fit (default all)")
    parser.add_argument("--variants", type=int, default=3,
                        help="validation persons' variants each candidate's scripted handover runs on (default 3)")
    parser.add_argument("--candidates", type=int, default=8,
                        help="the most candidates a topology runs scripted handovers for (default 8)")
    parser.add_argument("--read-share", type=float, default=0.9,
                        help="the least share of a shape's persons' variants read as the topology (default 0.9)")
    parser.add_argument("--way-in-margin", type=float, default=0.0, metavar="MM",
                        help="the least room (mm) the object keeps from the hand on its way in (default 0)")
    parser.add_argument("--offsets", choices=(*OFFSET_GRIDS, "palm"), default="narrow",
                        help="the grid of target offsets (OFFSET_GRIDS; palm: the object seated against the palm, "
                             "module docstring; default narrow)")
    parser.add_argument("--squeeze", type=float, default=SQUEEZE_RAD, metavar="RAD",
                        help=f"how far each finger closes past first contact, rad (default {SQUEEZE_RAD})")
    parser.add_argument("--least-fingers", type=int, default=0, metavar="N",
                        help="the fingers besides the thumb that must touch the object as the hand closes (default 0)")
    parser.add_argument("--tiny", action="store_true",
                        help="a smoke run of seconds (rp's first 2 candidates, no variants): its figures mean nothing")
    args = parser.parse_args(argv)
    if args.tiny:
        args.topologies, args.variants, args.candidates = ["rp"], 0, 1
    screened = 2 if args.tiny else None
    classify = GraspClassifier.load_default().classify
    found = {}
    for code in args.topologies:
        found[code] = fit_topology(code, classify, args.read_share, args.variants, args.candidates, screened,
                                   args.way_in_margin / 1000.0, args.offsets, args.squeeze,
                                   args.least_fingers)
        if found[code] is None:
            print(f"{code}: no fit", flush=True)
        else:
            shape, fit, closed = found[code]
            print(f"{code}: shape {shape}, {fit}, closed {closed.tolist()}", flush=True)
    fitted = sum(v is not None for v in found.values())
    print(f"summary: {fitted}/{len(found)} topologies fitted (the template and >= {max(args.variants - 1, 0)} of "
          f"{args.variants} validation persons held in the scripted handover, variants read >= {args.read_share:.0%})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
