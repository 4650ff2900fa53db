"""The receiver's motion: the seeded generator (hand.receiver_motion) and the kinematic env moving with it."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from handover_drake.hand.receiver_motion import (
    MOTION_KINDS,
    Drift,
    Hesitation,
    Reach,
    ReceiverMotion,
    Tremor,
    draw_receiver_path,
    minimum_jerk,
)
from handover_drake.hand.receivers import RECEIVERS
from handover_drake.hand.topologies import TOPOLOGIES, get_topology, model_affordances
from handover_drake.station.scenario import LoadScenario

X_WWAIT = RigidTransform([0.80, 0.05, 0.995])


def path(kind: str, seed: int = 0, topology: str = "wc", **fields):
    return draw_receiver_path(ReceiverMotion(kind=kind, **fields), np.random.default_rng(seed), X_WWAIT, topology)


def component(p, kind):
    return next(c for c in p.components if isinstance(c, kind))


def test_minimum_jerk_end_conditions():
    s, ds = minimum_jerk(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(s, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(ds, [0.0, 1.875, 0.0])  # the peak speed 1.875 D / T at mid-way
    h = 1e-4  # the acceleration (finite differences of ds) vanishes at both ends
    for tau in (0.0, 1.0):
        acceleration = (minimum_jerk(np.array(tau + h))[1] - minimum_jerk(np.array(tau - h))[1]) / (2 * h)
        assert abs(acceleration) < 1e-2


def test_static_draws_nothing_and_stays():
    rng = np.random.default_rng(5)
    state = rng.bit_generator.state
    p = draw_receiver_path(ReceiverMotion(), rng, X_WWAIT, "wh")
    assert rng.bit_generator.state == state
    assert p.is_static and p.topology_at(3.0) == "wh"
    assert p.X_WHand(2.0).IsExactlyEqualTo(X_WWAIT)


@pytest.mark.parametrize("kind", MOTION_KINDS[1:])
def test_seeded(kind):
    times = np.linspace(0.0, 12.0, 61)
    same = [path(kind, 3).offset(t) for t in times], [path(kind, 3).offset(t) for t in times]
    other = [path(kind, 4).offset(t) for t in times]
    np.testing.assert_array_equal(*same)
    assert not np.allclose(same[0], other)


def test_reach_ends_at_the_waiting_pose_with_zero_velocity_and_starts_near_the_body():
    motion = ReceiverMotion(kind="reach")
    for seed in range(50):
        p = path("reach", seed)
        reach = component(p, Reach)
        assert motion.reach_start[0] <= reach.start <= motion.reach_start[1]
        assert motion.reach_duration[0] <= reach.duration <= motion.reach_duration[1]
        assert motion.reach_distance[0] - 1e-12 <= np.linalg.norm(reach.offset) <= motion.reach_distance[1] + 1e-12
        assert reach.offset[0] > 0  # from the receiver's side, away from the robot at -x
        np.testing.assert_allclose(p.offset(0.0), reach.offset)
        np.testing.assert_allclose(p.velocity(reach.start), 0.0, atol=1e-12)
        end = reach.start + reach.duration
        np.testing.assert_allclose(p.offset(end), 0.0, atol=1e-12)
        np.testing.assert_allclose(p.velocity(end), 0.0, atol=1e-12)
        np.testing.assert_allclose(p.offset(end + 3.0), 0.0, atol=1e-12)
        speed = max(np.linalg.norm(p.velocity(t)) for t in np.linspace(reach.start, end, 41))
        assert speed <= 1.875 * np.linalg.norm(reach.offset) / reach.duration + 1e-9


@pytest.mark.parametrize("kind", ["mixed", "hesitate", "drift"])
def test_smooth_the_velocity_is_the_derivative_of_the_offset(kind):
    for seed in range(5):
        p = path(kind, seed)
        h = 1e-5
        for t in np.linspace(0.05, 11.0, 97):
            numeric = (p.offset(t + h) - p.offset(t - h)) / (2 * h)
            np.testing.assert_allclose(numeric, p.velocity(t), atol=2e-4)
        steps = np.diff([p.offset(t) for t in np.arange(0.0, 12.0, 0.01)], axis=0)
        assert np.linalg.norm(steps, axis=1).max() < 0.03  # no jumps: < 3 m/s over 10 ms


def test_drift_of_a_few_centimetres_and_hesitation_comes_back():
    motion = ReceiverMotion(kind="mixed", hesitate_share=1.0)
    for seed in range(20):
        p = path("mixed", seed, hesitate_share=1.0)
        drift = component(p, Drift)
        largest = max(np.linalg.norm(drift(t)[0]) for t in np.linspace(0.0, 15.0, 151))
        assert 1e-3 < largest <= 1.5 * motion.drift_amplitude[1]
        hesitation = component(p, Hesitation)
        assert motion.hesitate_retreat[0] <= np.linalg.norm(hesitation.retreat) <= motion.hesitate_retreat[1] + 1e-12
        np.testing.assert_allclose(hesitation(hesitation.start + hesitation.duration)[0], hesitation.retreat)
        np.testing.assert_allclose(hesitation(hesitation.start + 2 * hesitation.duration)[0], 0.0, atol=1e-12)


def test_tremor_lies_in_the_physiological_band():
    rate, duration = 1000.0, 10.0
    times = np.arange(0.0, duration, 1.0 / rate)
    for seed in range(10):
        p = path("drift", seed)
        tremor = component(p, Tremor)
        assert 8.0 <= tremor.frequency <= 12.0 and 1e-5 <= tremor.amplitude <= 1e-4
        signal = np.array([p.offset(t) for t in times]) @ tremor.direction
        spectrum = np.abs(np.fft.rfft((signal - signal.mean()) * np.hanning(len(signal))))
        frequencies = np.fft.rfftfreq(len(times), 1.0 / rate)
        fast = frequencies > 5.0  # above the drift
        peak = frequencies[fast][np.argmax(spectrum[fast])]
        assert 8.0 <= peak <= 12.0 and abs(peak - tremor.frequency) <= 0.11


def test_regrasp_changes_to_a_grasp_the_object_affords():
    for seed in range(20):
        for topology in TOPOLOGIES:
            p = path("regrasp", seed, topology)
            (t0, first), (t1, second) = p.grasps
            assert t0 == 0.0 and first == topology and second != topology
            assert second in model_affordances(get_topology(topology).object_name)
            assert p.topology_at(t1 - 1e-6) == topology and p.topology_at(t1) == second
    shares = [len(path("mixed", seed).grasps) > 1 for seed in range(400)]
    assert 0.1 < np.mean(shares) < 0.3  # regrasp_share 0.2


def test_the_phase_names_what_the_hand_is_doing():
    p = path("hesitate", 3)
    reach, hesitation = component(p, Reach), component(p, Hesitation)
    if reach.start > 1e-3:
        assert p.phase_at(reach.start - 1e-3) == "before_reach"
    assert p.phase_at(reach.start + 0.5 * reach.duration) == "reach"
    assert p.phase_at(hesitation.start + 0.5 * hesitation.duration) == "pull_back"
    assert p.phase_at(hesitation.start + 1.5 * hesitation.duration) == "come_again"
    assert p.phase_at(hesitation.start + 2.5 * hesitation.duration) == "still"
    r = path("regrasp", 3)
    change = r.grasps[1][0]
    assert r.phase_at(change + 0.5 * r.reshape_duration) == "reshape"
    assert path("drift", 3).phase_at(5.0) == "drift" and path("static").phase_at(5.0) == "still"


def test_the_drake_trajectory_matches_the_path():
    p = path("mixed", 2)
    trajectory = p.as_piecewise_pose()
    for t in np.linspace(0.0, 14.9, 37):
        np.testing.assert_allclose(trajectory.GetPose(t).translation(), p.X_WHand(t).translation(), atol=1e-6)
        np.testing.assert_allclose(trajectory.GetPose(t).rotation().matrix(), X_WWAIT.rotation().matrix(),
                                   atol=1e-9)


def test_the_scenario_holds_the_motion_and_rejects_bad_fields():
    scenario = LoadScenario(scenario_text="receiver_motion: {kind: mixed, reach_duration: [0.4, 0.9]}")
    assert scenario.receiver_motion.kind == "mixed" and scenario.receiver_motion.reach_duration == [0.4, 0.9]
    assert LoadScenario().receiver_motion.kind == "static"
    with pytest.raises(ValueError, match="unknown kind 'wobble'"):
        LoadScenario(scenario_text="receiver_motion: {kind: wobble}")
    with pytest.raises(ValueError, match="reach_start"):
        LoadScenario(scenario_text="receiver_motion: {kind: reach, reach_start: [2, 1]}")
    with pytest.raises(ValueError, match="regrasp_share"):
        ReceiverMotion(kind="mixed", regrasp_share=1.5).validate()


def hand_geometry_position(env):
    """The world position of one of the receiver hand's collision geometries now."""
    backend = env.backend
    query = backend.station.GetOutputPort("query_object").Eval(backend.station_context)
    return query.GetPoseInWorld(sorted(backend._human, key=lambda g: g.get_value())[0]).translation()


def test_a_moving_episode_moves_the_hand_and_the_target_and_keeps_the_still_trial():
    from handover_drake.rl.envs.handover_env import HandoverEnv

    still = HandoverEnv(topologies=["wc", "rp"])
    moving = HandoverEnv(topologies=["wc", "rp"], motion="reach", observation="pose_velocity")
    assert moving.observation_space.shape == (10,)
    for seed in (1, 2):
        _, info_still = still.reset(seed=seed)
        observation, _ = moving.reset(seed=seed)
        for field in ("topology", "waiting_posture", "sawyer_start"):  # the same trial, whatever the motion
            np.testing.assert_array_equal(getattr(still.episode, field), getattr(moving.episode, field))
        reach = component(moving.path, Reach)
        hand_start, target_start = hand_geometry_position(moving), moving.backend.X_WT.translation()
        np.testing.assert_allclose(target_start - still.backend.X_WT.translation(), reach.offset, atol=1e-12)
        np.testing.assert_allclose(hand_start - hand_geometry_position(still), reach.offset, atol=1e-12)
        speeds = []
        for _ in range(int(np.ceil((reach.start + reach.duration) / 0.1)) + 1):
            observation, *_ = moving.step(np.zeros(6))
            assert moving.observation_space.contains(observation)
            speeds.append(np.linalg.norm(observation[7:]))
        # at the waiting pose now: the hand's geometry and the target are the still receiver's
        np.testing.assert_allclose(hand_geometry_position(moving), hand_geometry_position(still), atol=1e-9)
        np.testing.assert_allclose(moving.backend.X_WT.translation(), still.backend.X_WT.translation(), atol=1e-9)
        assert max(speeds) > 0.1 and speeds[-1] < 1e-9


def test_static_motion_is_todays_env_and_the_shipped_observation():
    from handover_drake.rl.envs.handover_env import HandoverEnv

    today, static = HandoverEnv(topologies=["wh"]), HandoverEnv(topologies=["wh"], motion="static")
    assert today.observation_space == static.observation_space and today.observation_space.shape == (7,)
    rng = np.random.default_rng(0)
    for seed in (3, 4):
        observations = [today.reset(seed=seed)[0], static.reset(seed=seed)[0]]
        assert static.path is None
        np.testing.assert_array_equal(*observations)
        for _ in range(5):
            action = rng.uniform(-1, 1, 6)
            np.testing.assert_array_equal(today.step(action)[0], static.step(action)[0])


def test_a_regrasp_changes_the_receivers_posture_and_target():
    from handover_drake.rl.envs.handover_env import HandoverEnv

    env = HandoverEnv(topologies=["wc"], motion="regrasp")
    env.reset(seed=0)
    (_, first), (change, second) = env.path.grasps
    plant = env.backend.station.plant()

    def in_the_hand():  # the receiver's joints, and the target in the hand's frame
        context = plant.GetMyContextFromRoot(env.backend.station_context)
        X_HandT = env.path.X_WHand(env.backend.time).inverse() @ env.backend.X_WT
        return plant.GetPositions(context, env.backend.station.handles.receiver), X_HandT

    before = [in_the_hand()]
    while env.backend.time + 0.1 < change - 1e-9:
        env.step(np.zeros(6))
        before.append(in_the_hand())
    env.step(np.zeros(6))
    env.step(np.zeros(6))
    q_after, X_HandT_after = in_the_hand()
    q_before, X_HandT_before = before[0]
    for q, X_HandT in before:  # before the change the hand moves, but its grasp and target in it stay
        np.testing.assert_allclose(q, q_before)
        np.testing.assert_allclose(X_HandT.GetAsMatrix4(), X_HandT_before.GetAsMatrix4(), atol=1e-9)
    assert second != first and not np.allclose(q_after, q_before)
    assert np.linalg.norm(X_HandT_after.translation() - X_HandT_before.translation()) > 1e-3
    while env.backend.time < change + env.path.reshape_duration + 0.1:  # re-shaped: the new grasp's posture
        env.step(np.zeros(6))
    expected = plant.CreateDefaultContext()
    handles = env.backend.station.handles
    handles.receiver_hand.set_posture(plant, expected, handles.receiver, env.backend._moving.regrasp_posture)
    np.testing.assert_allclose(in_the_hand()[0], plant.GetPositions(expected, env.backend.station.handles.receiver))
    assert env.regrasp[0] == second


def test_the_reshaped_hand_leaves_the_held_object_room_at_its_new_target():
    from handover_drake.rl.envs.handover_env import HandoverEnv
    from handover_drake.station.receiver_target import REGRASP_ROOM

    env = HandoverEnv(topologies=["rc"], motion="regrasp")  # rc -> rp: the rp template pinches a pen, not the disk
    env.reset(seed=1)
    (change, second) = env.path.grasps[1]
    assert second == "rp"
    opened = env.backend._moving.regrasp_posture
    assert not np.allclose(opened, env.regrasp[1])  # the template leaves the disk no room: opened
    while env.backend.time < change + env.path.reshape_duration + 0.1:
        env.step(np.zeros(6))
    assert env.backend.object_clearance(env.backend.regrasp_target) >= REGRASP_ROOM
    again = HandoverEnv(topologies=["rc"], motion="regrasp")
    again.reset(seed=1)
    np.testing.assert_array_equal(again.backend._moving.regrasp_posture, opened)  # drawn once per seed


def test_bad_motions_are_named():
    from handover_drake.evaluation.runner import EvaluationSettings
    from handover_drake.rl.envs.handover_env import HandoverEnv

    with pytest.raises(ValueError, match="unknown motion"):
        HandoverEnv(motion="wobble")
    with pytest.raises(ValueError, match="unknown motion"):
        EvaluationSettings(run_dir="shipped", motion="wobble").validated()


def test_a_dynamic_episode_moves_the_hand_and_its_closing_twin_keeps_it_there():
    from handover_drake.rl.envs.handover_env import HandoverEnv

    env = HandoverEnv(fidelity="dynamic", topologies=["wc"], motion="reach")
    env.reset(seed=1)
    reach = component(env.path, Reach)
    backend = env.backend
    mount = backend.station.handles.receiver_mount

    def hand_offset():
        plant_context = backend.station.plant().GetMyContextFromRoot(backend.simulator.get_context())
        return mount.GetPoseInParentFrame(plant_context).translation() - env.path.X_WWait.translation()

    np.testing.assert_allclose(hand_offset(), reach.offset, atol=1e-12)
    for _ in range(int(np.ceil((reach.start + reach.duration) / 0.1)) + 1):
        _, _, _, truncated, info = env.step(np.zeros(6))
        assert not truncated
    np.testing.assert_allclose(hand_offset(), 0.0, atol=1e-9)  # at the waiting pose after the reach
    env.close_and_hold()
    np.testing.assert_allclose(hand_offset(), 0.0, atol=1e-9)
    env.reset(seed=2)  # the next episode starts where its own path does
    np.testing.assert_allclose(hand_offset(), component(env.path, Reach).offset, atol=1e-12)


def test_evaluate_motion_runs_the_shipped_policy_with_a_moving_receiver(tmp_path):
    from handover_drake.cli.evaluate import parse_args
    from handover_drake.evaluation.runner import evaluate

    assert parse_args(["shipped"]).motion == "static"
    results = evaluate(parse_args(["shipped", "--fidelity", "kinematic", "--motion", "reach", "--trials", "1",
                                   "--topologies", "wc", "--seed", "0", "--no-baseline", "--no-progress",
                                   "--out", str(tmp_path)]))
    assert results["motion"] == "reach" and len(results["trials"]) == 1
    with pytest.raises(SystemExit):
        parse_args(["shipped", "--motion", "wobble"])


class _ArrivedEnv:
    """An env whose object is at the target from the first step, the receiver's hand moving
    at ``speeds[k]`` after step k (then still)."""

    path = None  # the target's motion is in speeds alone

    def __init__(self, speeds):
        self.speeds, self.steps = list(speeds), 0
        self.unwrapped = self

    def _info(self):
        speed = self.speeds[self.steps - 1] if 0 < self.steps <= len(self.speeds) else 0.0
        return {"distance": 0.001, "orientation_error": np.zeros(3), "contact_count": 0, "contacts_so_far": 0,
                "solver_failure": False, "topology": "wc", "target_speed": speed}

    def reset(self, seed=None):
        self.steps = 0
        return np.zeros(7), self._info()

    def step(self, action):
        self.steps += 1
        return np.zeros(7), 0.0, True, False, self._info()

    def close_and_hold(self):
        return None


class _Still:
    name = "still"

    def act(self, observation):
        return np.zeros(6)


def test_the_closing_waits_for_the_hand_to_slow_down():
    from handover_drake.evaluation.protocol import CLOSING_HAND_SPEED, run_trial
    from handover_drake.trials.outcome import SETTLE_STEPS

    assert run_trial(_ArrivedEnv([]), _Still(), seed=0).steps == 1  # a still receiver: at once
    fast = [2 * CLOSING_HAND_SPEED] * 4
    assert run_trial(_ArrivedEnv(fast), _Still(), seed=0).steps == 5
    assert run_trial(_ArrivedEnv([1.0] * 50), _Still(), seed=0).steps == SETTLE_STEPS + 1  # never slows: the limit


@pytest.mark.parametrize("receiver", RECEIVERS)
def test_every_receiver_hand_moves(receiver):
    from handover_drake.rl.envs.handover_env import HandoverEnv

    still = HandoverEnv(topologies=["rc"], scenario_text=f"receiver: {receiver}")
    moving = HandoverEnv(topologies=["rc"], motion="reach", scenario_text=f"receiver: {receiver}")
    still.reset(seed=5)
    moving.reset(seed=5)
    reach = component(moving.path, Reach)
    np.testing.assert_allclose(moving.backend.X_WT.translation() - still.backend.X_WT.translation(), reach.offset,
                               atol=1e-12)
    while moving.backend.time < reach.start + reach.duration:
        moving.step(np.zeros(6))
    np.testing.assert_allclose(moving.backend.X_WT.translation(), still.backend.X_WT.translation(), atol=1e-9)


def test_a_regrasp_target_comes_in_from_its_way_in_and_turns_the_card_away_from_the_hand():
    from handover_drake.geometry import vector_length
    from handover_drake.grasp.object_symmetry import equivalent_poses
    from handover_drake.rl.envs.handover_env import HandoverEnv
    from handover_drake.tuning import REGRASP_WAY_IN

    env = HandoverEnv(topologies=["wt"], motion="regrasp")  # wt -> rp: the robot holds the card
    assert env.config.regrasp_way_in == REGRASP_WAY_IN > 0
    env.reset(seed=0)
    change = env.path.grasps[1][0]
    assert env.backend.regrasp_target is None
    while env.backend.time < change + env.path.reshape_duration + 0.1:
        env.step(np.zeros(6))
    backend, moving = env.backend, env.backend._moving
    X_WT_new, X_WT = backend.regrasp_target, backend.X_WT
    # backed off: the new target's orientation, REGRASP_WAY_IN from it, the held object clearer there
    np.testing.assert_allclose(X_WT.rotation().matrix(), X_WT_new.rotation().matrix(), atol=1e-12)
    assert vector_length(X_WT.translation() - X_WT_new.translation()) == pytest.approx(REGRASP_WAY_IN)
    assert backend.object_clearance(X_WT) > backend.object_clearance(X_WT_new)
    # the card turned so that the robot's hand is farthest from the receiver's of the card's equal poses
    X_OH, p_WHand = backend.station.handles.X_HO.inverse(), env.path.X_WHand(backend.time).translation()
    distances = [vector_length((X @ X_OH).translation() - p_WHand) for X in equivalent_poses(X_WT_new, "card")]
    assert vector_length((X_WT_new @ X_OH).translation() - p_WHand) == pytest.approx(max(distances))
    assert max(distances) > min(distances)
    # once the object reaches the backed-off target, the target is the new grasp's, and stays so
    time = backend.time
    np.testing.assert_allclose(moving.place(time, X_WT).GetAsMatrix4(), X_WT_new.GetAsMatrix4(), atol=1e-12)
    far = RigidTransform(X_WT.translation() + [-0.3, 0.0, 0.0])
    np.testing.assert_allclose(moving.place(time, far).GetAsMatrix4(), X_WT_new.GetAsMatrix4(), atol=1e-12)

    straight = HandoverEnv(topologies=["wt"], motion="regrasp", regrasp_way_in=0.0)  # straight in
    straight.reset(seed=0)
    while straight.backend.time < change + straight.path.reshape_duration + 0.1:
        straight.step(np.zeros(6))
    np.testing.assert_allclose(straight.backend.X_WT.GetAsMatrix4(), straight.backend.regrasp_target.GetAsMatrix4())
    with pytest.raises(ValueError, match="regrasp_way_in"):
        HandoverEnv(topologies=["wt"], regrasp_way_in=-0.01)


def test_the_reshaped_hand_opens_its_thumb_where_opening_the_fingers_leaves_no_room():
    from handover_drake.rl.envs.handover_env import HandoverEnv
    from handover_drake.station.receiver_target import REGRASP_ROOM

    env = HandoverEnv(topologies=["rp"], motion="regrasp")  # rp -> wt: the pen in a lateral pinch
    env.reset(seed=1)  # a receiver whose wt fingers, opened alone, leave the pen no 2 mm
    assert env.path.grasps[1][1] == "wt"
    _, waiting, closed = env.regrasp
    still = np.flatnonzero(np.asarray(closed) == np.asarray(waiting))  # the thumb's opposition, the spread
    opened = env.backend._moving.regrasp_posture
    assert len(still) and not np.allclose(opened[still], np.asarray(waiting)[still])
    while env.backend.time < env.path.grasps[1][0] + env.path.reshape_duration + 0.1:
        env.step(np.zeros(6))
    assert env.backend.object_clearance(env.backend.regrasp_target) >= REGRASP_ROOM
