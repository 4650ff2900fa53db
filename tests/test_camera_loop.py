"""The camera in the loop: the target filter, the topology evidence, the settings, the station."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator

from handover_drake.grasp.topology_evidence import TopologyEvidence
from handover_drake.hand.receiver_motion import ReceiverMotion, draw_receiver_path
from handover_drake.hand.topologies import TOPOLOGIES
from handover_drake.perception.target_filter import TargetFilterConfig, TargetPoseFilter
from handover_drake.station.scenario import LoadScenario

PERIOD = 0.1
X_WWAIT = RigidTransform(RollPitchYaw(0.0, 0.0, np.pi / 2), [0.8, 0.05, 0.995])
FRAME_NOISE = 0.001  # m: the measurements' noise in the filter tests (the rendered detector's at the waiting hand)


class FilterRun:
    """A TargetPoseFilter fed frame by frame through fixed input values."""

    def __init__(self, config: TargetFilterConfig = TargetFilterConfig()):
        self.filter = TargetPoseFilter(config, PERIOD, offset_s=0.0)
        self.simulator = Simulator(self.filter)
        self.context = self.simulator.get_mutable_context()
        self.frame(0, RigidTransform(np.full(3, np.nan)), 0.0)
        self.simulator.Initialize()

    def frame(self, k: int, X_WT: RigidTransform, confidence: float, topology: int = 0,
              near_robot_confidence: float = 0.0) -> None:
        """Frame ``k`` (at k * PERIOD) measured as ``X_WT``; the filter's outputs just after it."""
        self.filter.GetInputPort("X_WT_measured").FixValue(self.context, X_WT)
        self.filter.GetInputPort("confidence").FixValue(self.context, [confidence])
        self.filter.GetInputPort("topology").FixValue(self.context, [float(topology)])
        if self.filter.HasInputPort("near_robot_confidence"):
            self.filter.GetInputPort("near_robot_confidence").FixValue(self.context, [near_robot_confidence])
        self.simulator.AdvanceTo(k * PERIOD + 1e-6)

    def output(self, name: str):
        return self.filter.GetOutputPort(name).Eval(self.context)


def test_the_filter_tracks_a_reach_within_its_tolerance():
    """A reach (0.15-0.30 m in 0.5-1 s, peak speeds near 1 m/s) measured at 10 Hz with 1 mm of noise,
    read half-way between frames: the filtered position stays within 10 mm (median) and 40 mm (worst)
    of the true one, nearer than the last frame held while the hand moves, and once the hand waits
    its velocity is found to 4 cm/s (the mean over a second)."""
    rng = np.random.default_rng(1)
    path = draw_receiver_path(ReceiverMotion(kind="reach", reach_start=[0.5, 0.5]), rng, X_WWAIT, "wc")
    run = FilterRun()
    errors, held, moving, speeds = [], [], [], []
    for k in range(40):
        t = k * PERIOD
        measured = path.X_WHand(t).translation() + rng.normal(scale=FRAME_NOISE, size=3)
        run.frame(k, RigidTransform(path.X_WHand(t).rotation(), measured), 1.0)
        speeds.append(np.linalg.norm(run.output("velocity")[3:] - path.velocity(t)))
        run.simulator.AdvanceTo(t + PERIOD / 2)
        truth = path.X_WHand(t + PERIOD / 2).translation()
        errors.append(np.linalg.norm(run.output("X_WT").translation() - truth))
        held.append(np.linalg.norm(measured - truth))
        moving.append(np.linalg.norm(path.velocity(t)) > 0.02)
    assert np.median(errors) < 0.010 and max(errors) < 0.040, (np.median(errors), max(errors))
    errors, held = np.array(errors)[moving], np.array(held)[moving]
    assert np.mean(errors) < 0.75 * np.mean(held), (np.mean(errors), np.mean(held))
    assert np.mean(speeds[-10:]) < 0.04, speeds[-10:]  # the last second: the hand waits
    R_error = run.output("X_WT").rotation().inverse() @ path.X_WHand(0.0).rotation()
    assert R_error.ToAngleAxis().angle() < 0.01


def test_the_filter_predicts_through_an_occlusion_gap_with_growing_uncertainty():
    """A hand drifting at 5 cm/s, hidden for 0.8 s: the filter says so, predicts on at its velocity
    (nearer the hand than its last frame, and within three of its standard deviations), its
    uncertainty grows frame by frame, and falls again at the first frame seen."""
    velocity = np.array([0.05, 0.0, -0.02])
    truth = lambda t: X_WWAIT.translation() + velocity * t  # noqa: E731
    run = FilterRun()
    rng = np.random.default_rng(2)
    for k in range(15):
        run.frame(k, RigidTransform(X_WWAIT.rotation(), truth(k * PERIOD) + rng.normal(scale=FRAME_NOISE, size=3)), 1.0)
    seen = run.output("uncertainty")[0]
    gap = []
    for k in range(15, 23):
        run.frame(k, RigidTransform(np.full(3, np.nan)), 0.0)  # hidden: no hand in the frame
        assert run.output("occluded")[0] == 1.0
        gap.append(run.output("uncertainty")[0])
    assert seen < gap[0] and np.all(np.diff(gap) > 0), (seen, gap)
    error = np.linalg.norm(run.output("X_WT").translation() - truth(22 * PERIOD))
    held = np.linalg.norm(truth(14 * PERIOD) - truth(22 * PERIOD))  # the last frame seen, held
    assert error < held and error < 3 * gap[-1], (error, held, gap[-1])
    run.frame(23, RigidTransform(X_WWAIT.rotation(), truth(23 * PERIOD)), 1.0)
    assert run.output("occluded")[0] == 0.0 and run.output("uncertainty")[0] < gap[-1]


def test_with_a_hidden_velocity_time_the_velocity_decays_through_the_gap_and_the_prediction_stops():
    """``hidden_velocity_time`` 0.3 s: through a hidden gap the velocity falls by exp(-0.1 / 0.3) a
    frame and the predicted target comes to rest within 0.3 s of travel of the last frame seen."""
    velocity = np.array([0.05, 0.0, -0.02])
    run = FilterRun(TargetFilterConfig(hidden_velocity_time=0.3))
    for k in range(15):
        run.frame(k, RigidTransform(X_WWAIT.rotation(), X_WWAIT.translation() + velocity * k * PERIOD), 1.0)
    last_seen, speeds = np.array(run.output("X_WT").translation()), [np.linalg.norm(run.output("velocity")[3:])]
    for k in range(15, 35):
        run.frame(k, RigidTransform(np.full(3, np.nan)), 0.0)
        speeds.append(np.linalg.norm(run.output("velocity")[3:]))
    np.testing.assert_allclose(np.array(speeds[1:]) / speeds[:-1], np.exp(-PERIOD / 0.3), rtol=1e-5)
    travel = np.linalg.norm(run.output("X_WT").translation() - last_seen)
    assert 0.9 * 0.3 * speeds[0] < travel < 0.3 * speeds[0], (travel, speeds[0])
    with pytest.raises(ValueError, match="hidden_velocity_time must be > 0"):
        TargetFilterConfig(hidden_velocity_time=0.0).validate()


def test_a_low_confidence_frame_is_no_measurement_and_an_outlier_is_rejected_until_it_persists():
    config = TargetFilterConfig(acceleration=0.2, reacquire_frames=3)  # a hand known to move slowly
    run = FilterRun(config)
    for k in range(10):
        run.frame(k, X_WWAIT, 1.0)
    far = RigidTransform(X_WWAIT.rotation(), X_WWAIT.translation() + [0.0, 0.0, 0.25])  # a fit gone astray
    run.frame(10, far, config.min_confidence / 2)
    assert run.output("occluded")[0] == 1.0
    for k in (11, 12):
        run.frame(k, far, 1.0)
        assert np.linalg.norm(run.output("X_WT").translation() - X_WWAIT.translation()) < 0.005
    run.frame(13, far, 1.0)  # the third in a row: the hand is there
    assert np.linalg.norm(run.output("X_WT").translation() - far.translation()) < 1e-9


def test_the_near_robot_gate_measures_a_frame_near_the_robot_only_when_it_agrees_with_the_prediction():
    """A hand drifting at 5 cm/s that stops where the robot is at it (its frames near the robot:
    confidence 0, near-robot confidence 1): without the gate the filter predicts on through them;
    with it frames 1 mm from the hand are measured (the filter stops with the hand), a frame 5 cm
    off is not (no measurement: the target stays), and the next consistent frame is measured again."""
    velocity = np.array([0.05, 0.0, -0.02])
    stop = X_WWAIT.translation() + velocity * 14 * PERIOD
    runs = {gate: FilterRun(TargetFilterConfig(near_robot_gate=gate)) for gate in (0.0, 6.25)}
    assert not runs[0.0].filter.HasInputPort("near_robot_confidence")
    rng = np.random.default_rng(3)
    at = lambda p: RigidTransform(X_WWAIT.rotation(), p + rng.normal(scale=FRAME_NOISE, size=3))  # noqa: E731
    for k in range(15):
        seen = at(X_WWAIT.translation() + velocity * k * PERIOD)
        for run in runs.values():
            run.frame(k, seen, 1.0)
    for k in range(15, 20):
        near = at(stop)
        for run in runs.values():
            run.frame(k, near, 0.0, near_robot_confidence=1.0)
    assert runs[0.0].output("occluded")[0] == 1.0 and runs[6.25].output("occluded")[0] == 0.0
    errors = {gate: np.linalg.norm(run.output("X_WT").translation() - stop) for gate, run in runs.items()}
    assert errors[6.25] < 0.005 < 0.01 < errors[0.0], errors
    run = runs[6.25]
    run.frame(20, RigidTransform(X_WWAIT.rotation(), stop + [0.0, 0.05, 0.0]), 0.0, near_robot_confidence=1.0)
    assert run.output("occluded")[0] == 1.0 and np.linalg.norm(run.output("X_WT").translation() - stop) < 0.005
    run.frame(21, at(stop), 0.0, near_robot_confidence=1.0)
    assert run.output("occluded")[0] == 0.0 and np.linalg.norm(run.output("X_WT").translation() - stop) < 0.005


def test_the_near_robot_gate_is_refused_below_zero_or_above_the_outlier_gate():
    assert TargetFilterConfig(near_robot_gate=6.25).validate().near_robot_gate == 6.25
    for gate in (-1.0, 2 * TargetFilterConfig().innovation_gate):
        with pytest.raises(ValueError, match="near_robot_gate must be in"):
            TargetFilterConfig(near_robot_gate=gate).validate()
    assert TargetFilterConfig(innovation_gate=0.0, near_robot_gate=100.0).validate().near_robot_gate == 100.0


def test_a_new_topology_restarts_the_filter_at_its_target():
    run = FilterRun()
    for k in range(5):
        run.frame(k, X_WWAIT, 1.0, topology=0)
    moved = RigidTransform(X_WWAIT.rotation(), X_WWAIT.translation() + [0.05, 0.0, 0.0])
    run.frame(5, moved, 1.0, topology=3)
    assert np.linalg.norm(run.output("X_WT").translation() - moved.translation()) < 1e-9


def _evidence_run(frames: list[tuple[int, float, float]], persistence: int = 3) -> list[int]:
    """The held topology after each (topology, uncertain, confidence) frame."""
    evidence = TopologyEvidence(persistence, 0.3, PERIOD)
    simulator = Simulator(evidence)
    context = simulator.get_mutable_context()
    held = []
    for k, (topology, uncertain, confidence) in enumerate(frames):
        evidence.GetInputPort("topology").FixValue(context, [float(topology)])
        evidence.GetInputPort("uncertain").FixValue(context, [uncertain])
        evidence.GetInputPort("confidence").FixValue(context, [confidence])
        simulator.AdvanceTo(k * PERIOD + 1e-6)
        held.append(int(evidence.GetOutputPort("topology").Eval(context)[0]))
    return held


def test_the_topology_changes_only_after_evidence_over_several_frames():
    """A regrasp path's grasp frame by frame, with a one-frame and a two-frame misreading, an
    uncertain and a low-confidence frame of the new grasp: the estimate changes at the third
    frame in a row that reads the new grasp, not before."""
    path = draw_receiver_path(ReceiverMotion(kind="regrasp"), np.random.default_rng(4), X_WWAIT, "wc")
    (_, first), (change, second) = path.grasps
    old, new = TOPOLOGIES.index(first), TOPOLOGIES.index(second)
    frames = [(TOPOLOGIES.index(path.topology_at(k * PERIOD)), 0.0, 1.0) for k in range(60)]
    first_new = next(k for k, f in enumerate(frames) if f[0] == new)
    assert first_new > 6
    frames[2] = (new, 0.0, 1.0)  # one misread frame
    frames[4] = frames[5] = (new, 0.0, 1.0)  # two in a row
    frames[first_new + 1] = (new, 1.0, 1.0)  # the classifier unsure: no evidence
    frames[first_new + 2] = (new, 0.0, 0.1)  # a doubtful fit: no evidence
    held = _evidence_run(frames)
    switch = first_new + 4  # the new grasp's frames that count: first_new, +3, +4
    assert held[:switch] == [old] * switch and held[switch:] == [new] * (len(held) - switch), held


def test_the_first_evidence_sets_the_topology_and_uncertain_holds_until_then():
    evidence = TopologyEvidence(3, 0.3, PERIOD)
    context = evidence.CreateDefaultContext()
    assert evidence.GetOutputPort("uncertain").Eval(context)[0] == 1.0
    assert _evidence_run([(2, 1.0, 1.0), (4, 0.0, 1.0), (4, 0.0, 1.0)]) == [0, 4, 4]


@pytest.mark.parametrize("text, message", [
    ("{camera_loop: {enabled: true, topology_frames: 0}}", "topology_frames must be >= 1"),
    ("{camera_loop: {enabled: true, filter: {position_noise: 0}}}", "camera_loop.target filter: position_noise"),
    ("{camera_loop: {enabled: true, filter: {min_confidence: 2}}}", "min_confidence must be in"),
    ("{camera_loop: {enabled: true, filter: {reacquire_frames: 0}}}", "reacquire_frames"),
    ("{camera_loop: {enabled: true, filter: {hidden_velocity_time: 0}}}", "hidden_velocity_time must be > 0"),
    ("{camera_loop: {enabled: true, robot_margin_px: -1}}", "robot_margin_px must be >= 0 or null"),
    ("{camera_loop: {enabled: true, filter: {near_robot_gate: -1}}}", "camera_loop.target filter: near_robot_gate"),
    ("{target_from_keypoints: false}", "camera_loop needs keypoints_camera"),
])
def test_bad_camera_loop_settings_are_refused_clearly(text, message):
    with pytest.raises(ValueError, match=message):
        LoadScenario(scenario_name="handover_camera_loop", scenario_text=text)


def test_the_camera_loop_needs_a_camera_at_ten_frames_per_second():
    with pytest.raises(ValueError, match="camera_loop needs keypoints_camera"):
        LoadScenario(scenario_text="{camera_loop: {enabled: true}}")
    scenario = LoadScenario(scenario_name="handover_camera_loop")
    scenario.cameras["hand_camera"].fps = 2.0
    with pytest.raises(ValueError, match="at >= 10 frames per second, got fps 2"):
        scenario.validate()


def test_the_station_follows_a_reaching_hand_frame_by_frame():
    """The camera-in-the-loop station, the robot still, the hand reaching 0.15-0.30 m from its start:
    the camera finds it where it starts, and once it waits the filtered target lies within 5 mm of
    the moving hand's true target, its speed below 5 cm/s, the grasp read as the hand's."""
    from handover_drake.station.builder import MakeHandoverStation, receiver_waiting_positions
    from handover_drake.station.object_holds import AR10_PRESENT_POSTURE
    from handover_drake.station.receiver_target import target_of_hand_at

    motion = ReceiverMotion(kind="reach", reach_start=[0.2, 0.2], reach_duration=[0.5, 0.5])
    scenario = LoadScenario(scenario_name="handover_camera_loop").replace(topology="wc", receiver_motion=motion)
    station = MakeHandoverStation(scenario)
    path = draw_receiver_path(motion, np.random.default_rng(5), scenario.X_WHand.GetDeterministicValue(), "wc")
    simulator = Simulator(station)
    context = simulator.get_mutable_context()
    station.GetInputPort("ar10.position").FixValue(context, np.asarray(AR10_PRESENT_POSTURE))
    station.GetInputPort("receiver.position").FixValue(context, receiver_waiting_positions(scenario))
    plant = station.plant()
    station.GetInputPort("sawyer.X_WO_desired").FixValue(context, plant.EvalBodyPoseInWorld(
        station.GetSubsystemContext(plant, context), station.handles.object_body))
    station.place_receiver(context, path.X_WHand(0.0))
    simulator.Initialize()
    for piece in range(1, 131):
        simulator.AdvanceTo(piece * 0.01)
        station.place_receiver(context, path.X_WHand(piece * 0.01))
        if piece == 15:  # before the reach: the hand where it starts, far from where it waits
            X_true = target_of_hand_at(station, context, "wc", path.X_WHand(context.get_time()))
            assert np.linalg.norm(station.GetOutputPort("target.X_WT").Eval(context).translation()
                                  - X_true.translation()) < 0.03
    X_true = target_of_hand_at(station, context, "wc", path.X_WHand(context.get_time()))
    assert np.linalg.norm(station.GetOutputPort("target.X_WT").Eval(context).translation()
                          - X_true.translation()) < 0.005
    assert np.linalg.norm(station.GetOutputPort("target.velocity").Eval(context)[3:]) < 0.05
    assert station.recognized_topology(context) == "wc"
    assert station.GetOutputPort("target.uncertainty").Eval(context)[0] < 0.05


class _VelocityPolicy:
    """A stand-in for a ``pose_velocity`` policy: it stands still and keeps what it observed."""

    name = "still"
    observation_size = 10

    def __init__(self):
        self.observed = []

    def act(self, observation):
        self.observed.append(np.asarray(observation))
        return np.zeros(6)


def test_a_pose_velocity_policy_observes_the_filtered_target_velocity_and_its_twist_follows_it():
    from pydrake.systems.framework import DiagramBuilder

    from handover_drake.control.loops import add_policy_loop
    from handover_drake.control.twist_command import TwistScales
    from handover_drake.station.builder import MakeHandoverStation, receiver_waiting_positions

    with pytest.raises(ValueError, match="needs the station's filtered target.velocity"):
        add_policy_loop(DiagramBuilder(), MakeHandoverStation(LoadScenario()), _VelocityPolicy())
    scenario = LoadScenario(scenario_name="handover_camera_loop")
    station, policy, builder = MakeHandoverStation(scenario), _VelocityPolicy(), DiagramBuilder()
    builder.AddSystem(station)
    _, twist, observation, *_ = add_policy_loop(builder, station, policy, scales=TwistScales(follow_target=True))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station_context = station.GetMyMutableContextFromRoot(context)
    station.GetInputPort("ar10.position").FixValue(station_context, np.zeros(10))
    station.GetInputPort("receiver.position").FixValue(station_context, receiver_waiting_positions(scenario))
    simulator.AdvanceTo(0.35)
    X_WT = station.GetOutputPort("target.X_WT").Eval(station_context)
    v_T = X_WT.rotation().inverse() @ station.GetOutputPort("target.velocity").Eval(station_context)[3:]
    assert policy.observed and all(o.shape == (10,) for o in policy.observed)
    observed = observation.get_output_port().Eval(observation.GetMyContextFromRoot(context))
    np.testing.assert_allclose(observed[7:], v_T, atol=1e-6)
    assert np.linalg.norm(v_T) > 0  # the filter's estimate, not a zero
    np.testing.assert_allclose(twist.GetInputPort("V_WT").Eval(twist.GetMyContextFromRoot(context)),
                               station.GetOutputPort("target.velocity").Eval(station_context)[3:])
