"""The fast dynamic fidelity: scenario ``fast_hydroelastic`` against the evaluation's ``hydroelastic``."""

import numpy as np
import pytest

from handover_drake.control.servos import StraightLineServo
from handover_drake.control.twist_command import CONTROL_PERIOD
from handover_drake.evaluation.protocol import make_trial_env, run_trial
from handover_drake.rl.env_config import HandoverEnvConfig
from handover_drake.rl.envs.dynamic import HOLD_TIME_STEP
from handover_drake.station.builder import DIFF_IK_PERIOD
from handover_drake.station.scenario import LoadScenario
from handover_drake.trials.closing import TrialTiming
from handover_drake.trials.seeds import trial_seed


def _env(scenario_name: str, topology: str, **fields):
    return make_trial_env(HandoverEnvConfig(fidelity="dynamic", scenario_name=scenario_name,
                                            topologies=[topology], **fields))


def test_fast_hydroelastic_is_hydroelastic_at_a_coarser_step_that_divides_the_control_periods():
    fast, reference = (LoadScenario(scenario_name=name).plant_config for name in ("fast_hydroelastic", "hydroelastic"))
    assert fast.time_step > HOLD_TIME_STEP >= reference.time_step
    for period in (CONTROL_PERIOD, DIFF_IK_PERIOD):
        assert period / fast.time_step == pytest.approx(round(period / fast.time_step))
    fast.time_step = reference.time_step
    assert repr(fast) == repr(reference)


def test_close_and_hold_runs_on_the_fine_twin_and_hands_the_state_back():
    """From the same reset, the coarse station's closing and hold (on its 2 ms twin) are the
    2 ms station's, bit for bit, and the coarse env goes on stepping from their end."""
    timing = TrialTiming(close=0.2, hold=0.1)
    results, poses, envs = [], [], []
    for name in ("hydroelastic", "fast_hydroelastic"):
        env = _env(name, "rp")
        env.reset(seed=trial_seed(0, "rp", 0))
        results.append(env.unwrapped.close_and_hold(timing))
        poses.append(env.unwrapped.backend.X_WO.GetAsMatrix4())
        envs.append(env)
    assert results[0] == results[1]
    np.testing.assert_array_equal(poses[0], poses[1])
    fast = envs[1].unwrapped.backend
    assert fast.simulator.get_context().get_time() == pytest.approx(timing.close + timing.hold)
    fast.step(np.zeros(6))
    assert fast.simulator.get_context().get_time() == pytest.approx(timing.close + timing.hold + CONTROL_PERIOD)


@pytest.mark.parametrize("name", ["hydroelastic", "fast_hydroelastic"])
def test_a_simulation_that_fails_in_the_closing_drops_the_object_and_the_env_resets(name):
    env = _env(name, "rp")
    env.reset(seed=trial_seed(0, "rp", 0))
    backend = env.unwrapped.backend
    backend.closed_posture = np.full_like(backend.closed_posture, np.nan)  # Drake raises on a NaN desired state
    hold = env.unwrapped.close_and_hold(TrialTiming(close=0.2, hold=0.1))
    assert hold.held is False and np.isnan(hold.drift)
    env.reset(seed=trial_seed(0, "rp", 1))
    env.step(np.zeros(6))
    assert np.isfinite(env.unwrapped.backend.X_WO.translation()).all()


@pytest.mark.slow
def test_a_servo_trial_behind_the_shield_ends_the_same_in_both_scenarios():
    seed, servo = trial_seed(0, "rp", 0), StraightLineServo()
    old, new = (run_trial(_env(name, "rp", shield_margin=0.001), servo, seed)
                for name in ("hydroelastic", "fast_hydroelastic"))
    assert old.status == new.status == "SUCCESS"
    assert abs(old.position_error - new.position_error) <= 0.002
    assert abs(old.hold_drift - new.hold_drift) <= 0.003
