"""The camera in the loop: its real-time factor, the filtered target's error per motion kind, regrasps.

    python benchmarks/camera_loop.py [--trials 1] [--motions static reach ...] [--topologies wc ...]
        [--seed 0] [--station-seconds 5] [--camera-size 320 240] [--hidden-velocity-time S] [--robot-margin-px 4|none] [--near-robot-gate CHI2] [--profile] [--policy shipped] [--tiny]

Scenario ``handover_camera_loop`` (``station.camera_loop``: the camera at 10 frames per second,
keypoints -> topology evidence -> target -> filter every frame), one core.

1. **The station alone**: the camera-in-the-loop station with the robot holding still and the
   receiver's hand on a ``mixed`` path (seed base ``--seed``, wc) for ``--station-seconds``
   simulated seconds, the hand placed every 10 ms: the real-time factor on one core (simulated
   seconds per second of this process's CPU time, which the other jobs on a shared machine do
   not inflate; the wall-clock factor beside it).
2. **Handovers**: per motion kind, ``--trials`` per topology (seed ``trial_seed(--seed, topology,
   i)``: validation seeds by default), the policy ``--policy`` (the demo's: a shipped policy's name,
   default ``shipped``, or a training run folder) behind the 1 mm shield following the
   station's filtered target (``trials.policy_handover`` with a ``MovingHand``). At every control
   step the filtered target ``target.X_WT`` and the frame's own estimate ``target.X_WT_measured``
   are compared with the true target of the moving hand (``station.receiver_target.target_of_hand_at``):
   the median and the 90th percentile of the position error (mm), the share of steps the filter
   predicted without a measurement (occluded), the 90th percentile of the error of the filter's velocity
   ``target.velocity`` against the hand's (``ReceiverPath.velocity``; cm/s) on steps it measured
   and on steps it predicted (hidden); at the approach's end (the last control step before the
   closing, a touch or the time limit) the median filtered and frame errors and how many trials
   ended with the filter predicting, the loop's real-time factor on CPU time (policy,
   shield, camera and plant, the closing and the hold included); for ``regrasp`` trials whose grasp changed, whether the station's
   topology at the end is the new grasp; the trials' statuses. The last line is a one-line summary.

``--profile``: the station alone under cProfile (CPU time), its costliest functions printed.
``--tiny``: the station alone for 0.5 s and no handovers (seconds); the policy is loaded all the same.
"""

import argparse
import cProfile
import dataclasses
import os
import pstats
import time
from collections import Counter

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402
from tqdm import tqdm  # noqa: E402

from handover_drake.control.clearance_shield import ClearanceShield  # noqa: E402
from handover_drake.evaluation.protocol import CLOSING_HAND_SPEED  # noqa: E402
from handover_drake.hand.receiver_motion import MOTION_KINDS, PLACEMENT_PERIOD, ReceiverMotion  # noqa: E402
from handover_drake.hand.topologies import TOPOLOGIES  # noqa: E402
from handover_drake.cli.policy_option import add_policy_argument  # noqa: E402
from handover_drake.rl.run_folder import load_trained_policy  # noqa: E402
from handover_drake.station.builder import MakeHandoverStation, receiver_waiting_positions  # noqa: E402
from handover_drake.station.object_holds import AR10_PRESENT_POSTURE  # noqa: E402
from handover_drake.station.receiver_target import target_of_hand_at  # noqa: E402
from handover_drake.station.scenario import LoadScenario  # noqa: E402
from handover_drake.trials.defaults import SHIELD_MARGIN  # noqa: E402
from handover_drake.trials.outcome import Status  # noqa: E402
from handover_drake.trials.policy_handover import MovingHand, run_policy_handover  # noqa: E402
from handover_drake.trials.seeds import seed_range, trial_seed  # noqa: E402

SCENARIO = "handover_camera_loop"


def _scenario(kind: str, topology: str, settings=None):
    """The scenario with the hand on a ``kind`` path and the loop ``settings`` of the command line
    (``main``'s ``camera_size``, ``hidden_velocity_time``, ``robot_margin_px``, ``near_robot_gate``; None: the
    scenario's)."""
    scenario = LoadScenario(scenario_name=SCENARIO).replace(topology=topology, receiver_motion=ReceiverMotion(kind=kind))
    loop = scenario.camera_loop
    if settings is not None and settings.hidden_velocity_time is not None:
        loop.filter = dataclasses.replace(loop.filter, hidden_velocity_time=settings.hidden_velocity_time)
    if settings is not None and settings.near_robot_gate is not None:
        loop.filter = dataclasses.replace(loop.filter, near_robot_gate=settings.near_robot_gate)
    if settings is not None and settings.robot_margin_px is not None:
        loop.robot_margin_px = None if settings.robot_margin_px == "none" else int(settings.robot_margin_px)
    if settings is not None and settings.camera_size is not None:
        camera = scenario.cameras[scenario.keypoints_camera]
        camera.width, camera.height = settings.camera_size
    return scenario


def _errors(station, station_context, path) -> tuple[float, float]:
    """(filtered, frame) position errors (m) of the station's target against the moving hand's."""
    time_now = station_context.get_time()
    X_true = target_of_hand_at(station, station_context, path.topology_at(time_now), path.X_WHand(time_now))
    return tuple(float(np.linalg.norm(station.GetOutputPort(port).Eval(station_context).translation()
                                      - X_true.translation())) for port in ("target.X_WT", "target.X_WT_measured"))


def station_alone(seconds: float, seed: int, settings=None) -> dict:
    """The camera-in-the-loop station, robot still, hand on a mixed path: real-time factor and errors."""
    scenario = _scenario("mixed", "wc", settings)
    station = MakeHandoverStation(scenario)
    simulator = Simulator(station)
    context = simulator.get_mutable_context()
    station.GetInputPort("ar10.position").FixValue(context, np.asarray(AR10_PRESENT_POSTURE))
    station.GetInputPort("receiver.position").FixValue(context, receiver_waiting_positions(scenario))
    plant = station.plant()
    X_WO = plant.EvalBodyPoseInWorld(station.GetSubsystemContext(plant, context), station.handles.object_body)
    station.GetInputPort("sawyer.X_WO_desired").FixValue(context, X_WO)
    moving = MovingHand.draw(scenario, trial_seed(seed, "wc", 0), CLOSING_HAND_SPEED)
    station.place_receiver(context, moving.path.X_WHand(0.0))
    simulator.Initialize()
    errors, started, cpu = [], time.perf_counter(), time.process_time()
    for piece in range(1, int(round(seconds / PLACEMENT_PERIOD)) + 1):
        simulator.AdvanceTo(piece * PLACEMENT_PERIOD)
        station.place_receiver(context, moving.path.X_WHand(piece * PLACEMENT_PERIOD))
        if piece % 10 == 0:
            errors.append(_errors(station, context, moving.path))
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    filtered, frame = np.array(errors).T
    return {"rtf": seconds / cpu, "wall_rtf": seconds / wall, "wall_s": wall, "filtered_mm": 1000 * np.median(filtered),
            "frame_mm": 1000 * np.median(frame)}


def handover(kind: str, topology: str, seed: int, policy, shield, settings=None) -> dict:
    """One handover with the camera in the loop; its errors, occlusion share, real-time factor."""
    scenario = _scenario(kind, topology, settings)
    station = MakeHandoverStation(scenario)
    moving = MovingHand.draw(scenario, seed, CLOSING_HAND_SPEED)
    errors, occluded, velocity_errors, end = [], [], [], [0.0]

    def observe(station_context, final: bool) -> None:
        end[0] = station_context.get_time()
        if not final:
            errors.append(_errors(station, station_context, moving.path))
            occluded.append(station.GetOutputPort("target.occluded").Eval(station_context)[0] > 0.5)
            velocity = station.GetOutputPort("target.velocity").Eval(station_context)[3:]
            velocity_errors.append(float(np.linalg.norm(velocity - moving.path.velocity(end[0]))))

    cpu = time.process_time()
    outcome = run_policy_handover(station, policy, station.handles.receiver_hand.template_postures(topology)[1],
                                  shield, moving=moving, observer=observe)
    cpu = time.process_time() - cpu
    filtered, frame = np.array(errors).T
    changed = len(moving.path.grasps) > 1
    hidden, velocity_errors = np.array(occluded), np.array(velocity_errors)
    return {"status": outcome.status, "filtered": filtered, "frame": frame, "occluded": float(np.mean(occluded)),
            "end": (filtered[-1], frame[-1], hidden[-1]),
            "velocity_seen": velocity_errors[~hidden], "velocity_hidden": velocity_errors[hidden],
            "rtf": end[0] / cpu, "changed": changed,
            "new_grasp_seen": changed and outcome.recognized_topology == moving.path.grasps[-1][1]}


def _p90_cm(results, key: str) -> float:
    """The 90th percentile (cm/s) of the trials' ``key`` speeds (NaN where none)."""
    values = np.concatenate([r[key] for r in results])
    return 100 * float(np.percentile(values, 90)) if len(values) else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=1, help="handovers per topology and motion kind (default 1)")
    parser.add_argument("--motions", nargs="+", default=list(MOTION_KINDS), choices=MOTION_KINDS,
                        help="the motion kinds of the handovers (default: all)")
    parser.add_argument("--topologies", nargs="+", default=list(TOPOLOGIES), choices=TOPOLOGIES,
                        help="topology codes (default: all)")
    parser.add_argument("--seed", type=int, default=0, help="seed base (default 0, the validation range)")
    parser.add_argument("--station-seconds", type=float, default=5.0,
                        help="simulated seconds of the station alone (default 5)")
    parser.add_argument("--camera-size", type=int, nargs=2, metavar=("WIDTH", "HEIGHT"),
                        help="the loop camera's image size in pixels, its field of view kept (default: the "
                             "scenario's, 320 240)")
    parser.add_argument("--hidden-velocity-time", type=float, metavar="SECONDS",
                        help="the target filter's velocity e-folding time while it predicts without a "
                             "measurement (inf: constant; default: the scenario's)")
    parser.add_argument("--robot-margin-px", metavar="PIXELS|none",
                        help="a frame with a keypoint this near the robot's pixels is no measurement (none: such "
                             "frames count; default: the scenario's)")
    parser.add_argument("--near-robot-gate", type=float, metavar="CHI2",
                        help="the target filter measures a frame near the robot's pixels when its innovation's "
                             "chi-square lies within this bound (0: never; default: the scenario's)")
    parser.add_argument("--profile", action="store_true",
                        help="profile the station alone (cProfile on CPU time) and print its 15 costliest functions")
    add_policy_argument(parser)
    parser.add_argument("--tiny", action="store_true", help="the station alone for 0.5 s, no handovers (seconds)")
    args = parser.parse_args()
    if args.trials < 0 or args.station_seconds <= 0:
        parser.error("--trials must be >= 0 and --station-seconds > 0")
    if args.hidden_velocity_time is not None and not args.hidden_velocity_time > 0:
        parser.error(f"--hidden-velocity-time must be > 0 (inf: constant), got {args.hidden_velocity_time}")
    if args.robot_margin_px not in (None, "none") and not (args.robot_margin_px.isdigit()):
        parser.error(f"--robot-margin-px must be a number of pixels >= 0 or none, got {args.robot_margin_px}")
    if args.near_robot_gate is not None and not args.near_robot_gate >= 0:
        parser.error(f"--near-robot-gate must be >= 0 (0: off), got {args.near_robot_gate}")
    if args.camera_size is not None and min(args.camera_size) < 16:
        parser.error(f"--camera-size must be at least 16 x 16 pixels, got {args.camera_size}")
    if args.tiny:
        args.trials, args.station_seconds = 0, 0.5
    try:
        policy = load_trained_policy(args.policy)
    except (FileNotFoundError, ValueError) as error:
        parser.error(f"--policy {args.policy}: {error}")
    loop = _scenario("static", "wc", args).camera_loop
    size = "x".join(map(str, args.camera_size)) if args.camera_size else "320x240"
    print(f"{SCENARIO}: camera at 10 frames per second, {size} pixels, one core; {seed_range(args.seed, max(args.trials, 1))} seeds "
          f"(base {args.seed}); policy {policy.name}; the filter's hidden velocity time "
          f"{loop.filter.hidden_velocity_time:g} s, robot margin {loop.robot_margin_px} px, near-robot gate "
          f"{loop.filter.near_robot_gate:g}")
    profile = cProfile.Profile(time.process_time) if args.profile else None
    if profile:
        profile.enable()
    alone = station_alone(args.station_seconds, args.seed, args)
    if profile:
        profile.disable()
        print("station alone, profiled (CPU seconds, the profiler's overhead included):")
        pstats.Stats(profile).sort_stats("tottime").print_stats(15)
    print(f"station alone ({args.station_seconds:g} s, robot still, mixed hand): real-time factor {alone['rtf']:.2f}x on "
          f"CPU time ({alone['wall_rtf']:.2f}x on the wall clock, {alone['wall_s']:.1f} s); target error median filtered {alone['filtered_mm']:.1f} mm, "
          f"frame {alone['frame_mm']:.1f} mm")
    summary = [policy.name, f"station alone {alone['rtf']:.2f}x real time"]
    if args.trials:
        shield = ClearanceShield(margin=SHIELD_MARGIN)
        print(f"handovers: {policy.name} behind the {1000 * SHIELD_MARGIN:g} mm shield, {args.trials} per topology")
        print(f"{'motion':<9} {'trials':>6} {'success':>8} {'filtered mm p50/p90':>20} {'frame mm p50/p90':>17} "
              f"{'occluded':>9} {'velocity err p90 cm/s seen/hidden':>26} {'end mm filtered/frame, hidden':>30} "
              f"{'loop RTF':>9}  statuses")
        regrasps = []
        for kind in args.motions:
            trials = [(topology, i) for topology in args.topologies for i in range(args.trials)]
            results = [handover(kind, topology, trial_seed(args.seed, topology, i), policy, shield, args)
                       for topology, i in tqdm(trials, desc=f"{kind} handovers", unit="trial", leave=False)]
            filtered = np.concatenate([r["filtered"] for r in results])
            frame = np.concatenate([r["frame"] for r in results])
            success = np.mean([r["status"] == Status.SUCCESS for r in results])
            print(f"{kind:<9} {len(results):>6} {100 * success:>7.1f}% "
                  f"{1000 * np.median(filtered):>9.1f}/{1000 * np.percentile(filtered, 90):<10.1f}"
                  f"{1000 * np.median(frame):>7.1f}/{1000 * np.percentile(frame, 90):<9.1f}"
                  f"{100 * np.mean([r['occluded'] for r in results]):>8.1f}% "
                  f"{_p90_cm(results, 'velocity_seen'):>23.1f}/{_p90_cm(results, 'velocity_hidden'):<9.1f}"
                  f"{1000 * np.median([r['end'][0] for r in results]):>16.1f}/"
                  f"{1000 * np.median([r['end'][1] for r in results]):<6.1f}{sum(r['end'][2] for r in results):>3} of "
                  f"{len(results):<3}"
                  f"{np.mean([r['rtf'] for r in results]):>8.2f}x  "
                  + ", ".join(f"{status.name.lower()} {count}" for status, count in
                              sorted(Counter(r["status"] for r in results).items(), key=lambda item: item[0].name)))
            summary.append(f"{kind} {1000 * np.median(filtered):.1f} mm")
            regrasps += [r["new_grasp_seen"] for r in results if r["changed"]]
        if regrasps:
            print(f"regrasps: the station's topology ended as the new grasp in {sum(regrasps)} of {len(regrasps)}")
            summary.append(f"regrasp {sum(regrasps)}/{len(regrasps)} new grasp")
    print("summary: " + "; ".join(summary))


if __name__ == "__main__":
    main()
