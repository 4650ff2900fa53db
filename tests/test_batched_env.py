"""HandoverDrakeBatched (rl.envs.batched): its numpy kinematics and rotations against Drake,
and its episodes against the single kinematic env's, trial by trial."""

import gymnasium as gym
import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

from handover_drake.control.servos import CorridorServo
from handover_drake.geometry import rotation_about, rotation_from_vector
from handover_drake.hand.topologies import TOPOLOGIES
from handover_drake.rl.config import load_preset
from handover_drake.rl.envs import array_rotations
from handover_drake.rl.envs.batched import make_batched_env
from handover_drake.rl.envs.chain_kinematics import ChainKinematics
from handover_drake.rl.env_config import HandoverEnvConfig
from handover_drake.rl.envs.registration import ENV_ID
from handover_drake.station.builder import MakeHandoverStation, MakeSawyerControlPlant
from handover_drake.station.scenario import LoadScenario
from handover_drake.trials.outcome import Status


def test_chain_kinematics_match_the_control_plant():
    station = MakeHandoverStation(LoadScenario())
    plant = MakeSawyerControlPlant(station.handles, station.scenario)
    chain = ChainKinematics(plant)
    q = np.random.default_rng(0).uniform(-2.0, 2.0, (6, 7))
    body, R_BF, p_BF = chain.frame_offset(plant, "held_object")
    R, p, J = chain.frame_pose_and_jacobian(chain.body_poses(q), body, R_BF, p_BF)
    context, frame = plant.CreateDefaultContext(), plant.GetFrameByName("held_object")
    for i in range(len(q)):
        plant.SetPositions(context, q[i])
        X = frame.CalcPoseInWorld(context)
        J_drake = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kQDot, frame, np.zeros(3),
                                                    plant.world_frame(), plant.world_frame())
        np.testing.assert_allclose(R[i], X.rotation().matrix(), atol=1e-14)
        np.testing.assert_allclose(p[i], X.translation(), atol=1e-14)
        np.testing.assert_allclose(J[i], J_drake, atol=1e-14)


def test_array_rotations_match_drake():
    rng = np.random.default_rng(1)
    R = np.array([RotationMatrix(RollPitchYaw(rng.uniform(-3.2, 3.2, 3))).matrix() for _ in range(300)])
    R[0], R[1] = np.eye(3), RotationMatrix.MakeXRotation(np.pi).matrix()
    R[2] = RotationMatrix.MakeZRotation(3.1).matrix()
    expected = [RotationMatrix(M).ToAngleAxis() for M in R]
    np.testing.assert_allclose(array_rotations.rotation_vector(R), [a.axis() * a.angle() for a in expected],
                               atol=1e-12)
    v = rng.normal(size=(50, 3))
    v[0] = 0.0
    np.testing.assert_allclose(array_rotations.rotation_from_vector(v),
                               [rotation_from_vector(x).matrix() for x in v], atol=1e-15)
    axis, angle = v[1:] / np.linalg.norm(v[1:], axis=1)[:, None], rng.uniform(0, 3, 49)
    np.testing.assert_allclose(array_rotations.rotation_about(axis, angle),
                               [rotation_about(a, t).matrix() for a, t in zip(axis, angle)], atol=1e-15)


def _compare(config, slots: int, steps: int, seed: int):
    """Runs the batched env and ``slots`` single envs (seeds seed, seed + 1, ...) on the same
    noisy corridor-servo actions; asserts that every step agrees; returns the statuses of
    the episodes that ended."""
    batched = make_batched_env(config, slots, max_episode_steps=60)
    singles = [gym.make(ENV_ID, config=config, max_episode_steps=60) for _ in range(slots)]
    batched.seed(seed)
    observations = batched.reset()
    starts = [env.reset(seed=seed + i) for i, env in enumerate(singles)]
    np.testing.assert_array_equal(observations, [o for o, _ in starts])
    infos = [info for _, info in starts]
    assert [i["topology"] for i in batched.reset_infos] == [i["topology"] for i in infos]
    servo, rng, ended = CorridorServo(), np.random.default_rng(seed), []
    for _ in range(steps):
        actions = np.array([np.clip(servo.act(o, i["topology"]) + rng.normal(0, 0.5, 6), -1, 1)
                            for o, i in zip(observations, infos)], dtype=np.float32)
        observations, rewards, dones, batch_infos = batched.step(actions)
        for slot, env in enumerate(singles):
            observation, reward, terminated, truncated, info = env.step(actions[slot])
            got = batch_infos[slot]
            assert dones[slot] == (terminated or truncated)
            assert got["status"] == info["status"] and got["contact_count"] == info["contact_count"]
            assert got["contacts_so_far"] == info["contacts_so_far"] and got["reached"] == info["reached"]
            assert got["distance"] == pytest.approx(info["distance"], abs=1e-12)
            np.testing.assert_allclose(got["orientation_error"], info["orientation_error"], atol=1e-12)
            assert rewards[slot] == pytest.approx(reward, rel=1e-6)
            if dones[slot]:
                ended.append(info["status"])
                assert got["TimeLimit.truncated"] == (truncated and not terminated)
                np.testing.assert_allclose(got["terminal_observation"], observation, atol=1e-6)
                observation, info = env.reset()
                assert batched.reset_infos[slot]["topology"] == info["topology"]
            np.testing.assert_allclose(observations[slot], observation, atol=1e-6)
            infos[slot] = info
    return ended


@pytest.mark.parametrize("topology", TOPOLOGIES)
def test_batched_episodes_match_the_single_env(topology):
    config = load_preset("default").env.replace(topologies=[topology])
    ended = _compare(config, slots=3, steps=130, seed=11)
    assert len(ended) >= 6


def test_batched_episodes_match_the_single_env_with_a_touch_margin():
    """The clearance preset's touching test (``touch_margin``: signed distances), and touches."""
    config = load_preset("clearance").env
    ended = _compare(config, slots=4, steps=150, seed=5)
    assert Status.FAILURE_HUMAN_CONTACT in ended and Status.SUCCESS in ended


def test_batched_env_under_sb3_wrappers_reports_episodes_with_status():
    env = VecNormalize(VecMonitor(make_batched_env(HandoverEnvConfig(topologies=["wc"]), 4, max_episode_steps=5),
                                  info_keywords=("status",)))
    env.seed(0)
    env.reset()
    for _ in range(5):
        _, _, dones, infos = env.step(np.zeros((4, 6), dtype=np.float32))
    assert dones.all() and all(info["episode"]["l"] == 5 and info["status"] for info in infos)
    env.close()


def test_batched_env_refuses_what_it_does_not_model():
    config = load_preset("default").env
    with pytest.raises(ValueError, match="kinematic"):
        make_batched_env(config.replace(fidelity="dynamic", near_start_fraction=0.0), 2)
    with pytest.raises(ValueError, match="shield"):
        make_batched_env(config.replace(shield_margin=0.001), 2)
    with pytest.raises(ValueError, match="still receiver"):
        make_batched_env(config.replace(motion="drift"), 2)
    with pytest.raises(ValueError, match="still receiver"):
        make_batched_env(config.replace(observation="pose_velocity"), 2)
    env = make_batched_env(config.replace(topologies=["wc"]), 2)
    env.reset()
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full((2, 6), np.nan))


def test_batched_demonstrations_are_whole_episodes_of_the_servo():
    from handover_drake.rl.imitation import collect_batched_demonstrations

    env = make_batched_env(HandoverEnvConfig(topologies=["wc", "rp"]), 3, max_episode_steps=10)
    env.seed(0)
    observations, actions = collect_batched_demonstrations(env, episodes=4, seed=0, progress=False)
    assert observations.shape == (40, 7) and actions.shape == (40, 6)
    assert np.abs(actions).max() <= 1.0


def test_train_batched_smoke_run(tmp_path):
    from handover_drake.cli.train import main
    from handover_drake.rl.config import read_run_config

    main(["--test", "--batched", "2", "--run-dir", str(tmp_path / "run"), "--no-progress"])
    config = read_run_config(tmp_path / "run")
    assert config.vec_env == "batched" and config.n_envs == 2
    assert (tmp_path / "run" / "model.zip").is_file() and (tmp_path / "run" / "pretrained.zip").is_file()


@pytest.mark.slow
def test_pipeline_rebuilds_the_three_stages_and_keeps_finished_ones(tmp_path, capsys):
    from handover_drake.cli.train import main
    from handover_drake.rl.config import read_run_config

    from handover_drake.rl.pipeline import stage_times

    root = tmp_path / "rebuild"
    main(["--pipeline", str(root), "--test", "--batched", "2", "--seed", "3", "--no-progress"])
    assert set(stage_times(capsys.readouterr().out)) == {"default", "clearance", "dynamic"}
    stages = {stage: read_run_config(root / stage) for stage in ("default", "clearance", "dynamic")}
    assert all(config.seed == 3 for config in stages.values())
    assert stages["default"].vec_env == "batched" and stages["clearance"].vec_env == "batched"
    assert stages["dynamic"].vec_env == "subproc" and stages["dynamic"].init_from == str(root / "clearance")
    assert all((root / stage / "model.zip").is_file() for stage in stages)
    main(["--pipeline", str(root), "--test", "--no-progress"])
    assert capsys.readouterr().out.count("(it has its model.zip)") == 3


def test_pipeline_stages_configs(tmp_path):
    from handover_drake.rl.pipeline import PIPELINE_TIMESTEPS, stage_config

    default = stage_config("default", None, batched=64)
    assert default.vec_env == "batched" and default.n_envs == 64 and not default.init_from
    dynamic = stage_config("dynamic", tmp_path / "clearance", batched=64)
    assert dynamic.total_timesteps == PIPELINE_TIMESTEPS["dynamic"] and dynamic.vec_env == "subproc"
    assert dynamic.init_from == str(tmp_path / "clearance")


def test_the_pipelines_batched_clearance_stage_takes_its_own_minibatches_and_the_seed_reaches_every_stage(tmp_path):
    from handover_drake.rl.pipeline import BATCHED_STAGE_CHANGES, stage_config

    preset = load_preset("clearance")
    batched = stage_config("clearance", tmp_path / "default", batched=128, seed=7)
    assert batched.vec_env == "batched" and batched.n_envs == 128 and batched.seed == 7
    assert batched.batch_size == BATCHED_STAGE_CHANGES["clearance"]["batch_size"] != preset.batch_size
    unbatched = stage_config("clearance", tmp_path / "default", batched=0)
    assert unbatched.vec_env == preset.vec_env and unbatched.batch_size == preset.batch_size
    assert unbatched.seed == preset.seed
    smoke = stage_config("clearance", None, batched=128, test=True)
    assert smoke.vec_env == "batched" and smoke.n_envs <= 2 and smoke.batch_size < batched.batch_size
