"""python -m handover_drake.train: --test run folder, --resume, presets and clear errors."""

import dataclasses
import zipfile

import numpy as np
import pytest
import yaml

from handover_drake.cli.train import main
from handover_drake.rl.config import ImitationConfig, load_preset, read_run_config
from handover_drake.rl.run_folder import check_model_file, latest_checkpoint


pytestmark = pytest.mark.slow  # simulation-heavy, training or notebooks

@pytest.fixture(scope="module")
def test_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("runs") / "run"
    main(["--test", "--run-dir", str(run_dir), "--no-progress"])
    return run_dir


def test_train_test_mode_writes_a_complete_run_folder(test_run):
    for name in ("config.yml", "command.txt", "model.zip", "best_model.zip", "best_vecnormalize.pkl",
                 "vecnormalize.pkl", "pretrained.zip", "pretrained_vecnormalize.pkl"):
        assert (test_run / name).is_file(), name
    assert list((test_run / "tb").rglob("events.out.tfevents.*"))
    config = read_run_config(test_run)
    assert config.total_timesteps == 256 and config.preset == "default"
    assert latest_checkpoint(test_run)[2] == 256
    assert "--test" in (test_run / "command.txt").read_text()


def test_vec_env_dummy_keeps_every_env_in_the_training_process(test_run):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from handover_drake.rl.training import make_vec_env

    config = read_run_config(test_run)
    assert (config.n_envs, config.vec_env) == (2, "dummy")  # the default preset, shrunk: its envs in-process
    env = make_vec_env(config, 2)
    try:
        assert isinstance(env, DummyVecEnv) and env.num_envs == 2
        assert len({tuple(np.round(obs, 6)) for obs in env.reset()}) == 2  # two envs, two seeds
    finally:
        env.close()
    assert load_preset("dynamic").vec_env == "subproc"  # the dynamic env is simulation-bound: a process per env
    with pytest.raises(ValueError, match="vec_env must be one of"):
        config.replace(vec_env="threads")


def test_no_evaluation_keeps_the_cloned_policy_as_best_while_the_actor_is_frozen(tmp_path):
    from handover_drake.rl.config import test_config
    from handover_drake.rl.training import train

    config = test_config(load_preset("default"))
    config = config.replace(n_envs=1, n_steps=64, eval_freq=64,
                            imitation=dataclasses.replace(config.imitation, freeze_actor_steps=128))
    train(config, tmp_path, progress_bar=False)
    evaluated = np.load(tmp_path / "eval" / "evaluations.npz")["timesteps"]
    assert list(evaluated) == [192, 256]  # not at 64 and 128: the actor was frozen until then
    assert (tmp_path / "best_model.zip").is_file()


def test_the_best_model_keeps_the_statistics_of_the_moment_it_was_saved_and_ships_them(tmp_path):
    import pickle

    from handover_drake.rl.config import test_config
    from handover_drake.rl.run_folder import load_trained_policy, ship_run
    from handover_drake.rl.training import train

    def count(path):
        with open(path, "rb") as f:
            return pickle.load(f).obs_rms.count

    run_dir = tmp_path / "run"
    # evaluations (and checkpoints) at 96 and 192 steps, training on to 256: the best is never the final
    config = test_config(load_preset("default")).replace(n_envs=1, n_steps=64, eval_freq=96, checkpoint_freq=96)
    train(config, run_dir, progress_bar=False)
    evaluations = np.load(run_dir / "eval" / "evaluations.npz")
    assert list(evaluations["timesteps"]) == [96, 192]
    best_step = int(evaluations["timesteps"][np.argmax(evaluations["results"].mean(axis=1))])
    best = count(run_dir / "best_vecnormalize.pkl")
    # the checkpoint of the best evaluation's step holds the training statistics of that moment
    assert best == count(run_dir / "checkpoints" / f"rl_model_vecnormalize_{best_step}_steps.pkl")
    final = count(run_dir / "vecnormalize.pkl")
    assert final - best == pytest.approx(256 - best_step)  # one observation a step since (one env)
    assert load_trained_policy(run_dir, "best").obs_normalizer.obs_rms.count == best
    assert load_trained_policy(run_dir, "final").obs_normalizer.obs_rms.count == final

    shipped = tmp_path / "shipped"
    shipped.mkdir()
    ship_run(run_dir, shipped)
    assert (shipped / "vecnormalize.pkl").read_bytes() == (run_dir / "best_vecnormalize.pkl").read_bytes()
    assert load_trained_policy(shipped, "best").obs_normalizer.obs_rms.count == best

    (run_dir / "best_vecnormalize.pkl").unlink()  # a run folder written before the best model had its own
    assert load_trained_policy(run_dir, "best").obs_normalizer.obs_rms.count == final


def test_resume_continues_from_the_newest_checkpoint(test_run):
    from stable_baselines3 import PPO

    main(["--resume", str(test_run), "--total-timesteps", "384", "--no-progress"])
    assert PPO.load(test_run / "model.zip", device="cpu").num_timesteps == 384
    assert len((test_run / "command.txt").read_text().splitlines()) == 2
    assert read_run_config(test_run).total_timesteps == 384


def test_init_from_starts_a_new_run_from_another_runs_policy(test_run, tmp_path):
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from handover_drake.rl.config import test_config
    from handover_drake.rl.run_folder import load_trained_policy
    from handover_drake.rl.training import _policy_of_run, make_vec_env

    config = test_config(load_preset("dynamic")).replace(init_from=str(test_run))
    trained = load_trained_policy(test_run)
    env = VecNormalize(make_vec_env(config, 1))
    try:
        model = _policy_of_run(config, trained, env, tmp_path)
        source = PPO.load(test_run / "best_model.zip", device="cpu")
        for name, value in source.policy.state_dict().items():
            torch.testing.assert_close(model.policy.state_dict()[name], value)
        statistics = VecNormalize.load(str(test_run / "best_vecnormalize.pkl"), env.venv)
        np.testing.assert_array_equal(env.obs_rms.mean, statistics.obs_rms.mean)
    finally:
        env.close()
    run_dir = tmp_path / "fine_tuned"
    main(["--preset", "dynamic", "--init-from", str(test_run), "--test", "--run-dir", str(run_dir), "--no-progress"])
    fine_tuned = read_run_config(run_dir)
    assert fine_tuned.init_from == str(test_run) and fine_tuned.env.fidelity == "dynamic"
    assert (run_dir / "best_model.zip").is_file() and not (run_dir / "pretrained.zip").exists()
    wide = config.replace(net_arch=[32, 32])
    env = VecNormalize(make_vec_env(wide, 1))
    try:
        with pytest.raises(ValueError, match="net_arch"):
            _policy_of_run(wide, trained, env, tmp_path)
    finally:
        env.close()
    no_source = tmp_path / "from_nothing"
    with pytest.raises(FileNotFoundError, match="run folder not found"):
        main(["--preset", "dynamic", "--init-from", str(tmp_path / "missing"), "--test", "--run-dir", str(no_source)])
    assert not no_source.exists()  # the missing source is found before the run folder is written


def test_presets_paper_and_default():
    paper = load_preset("paper")
    assert paper.learning_rate == pytest.approx(1.6e-6) and paper.batch_size == 32
    assert paper.total_episodes == 20000 and paper.total_timesteps == 20000 * 100
    assert load_preset("default").learning_rate > paper.learning_rate
    assert paper.imitation is None and load_preset("default").imitation == ImitationConfig(
        episodes=600, epochs=30, action_noise=0.3, learning_rate=1.0e-3, freeze_actor_steps=50000)


def test_test_mode_episodes_time_out_at_its_shorter_step_limit(test_run):
    from handover_drake.rl.training import make_vec_env

    config = read_run_config(test_run)
    env = make_vec_env(config, 1).envs[0]
    env.reset(seed=0)
    steps, truncated = 0, False
    while not truncated:
        *_, terminated, truncated, _ = env.step(np.zeros(6, dtype=np.float32))
        steps += 1
        assert not terminated
    assert steps == config.max_episode_steps == 40


def test_bad_input_gives_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown preset 'fastest'"):
        load_preset("fastest")
    with pytest.raises(FileNotFoundError, match="run folder not found"):
        read_run_config(tmp_path / "missing")
    with pytest.raises(FileNotFoundError, match="no config.yml"):
        read_run_config(tmp_path)
    (tmp_path / "config.yml").write_text(yaml.safe_dump({"learning_rate": 1e-3, "warp_drive": True}))
    with pytest.raises(ValueError, match="warp_drive"):
        read_run_config(tmp_path)
    (tmp_path / "config.yml").write_text("n_envs: [unclosed")
    with pytest.raises(ValueError, match="malformed config"):
        read_run_config(tmp_path)
    (tmp_path / "config.yml").write_text(yaml.safe_dump({"imitation": {"episodes": 3, "tunnel": 2}}))
    with pytest.raises(ValueError, match="tunnel"):
        read_run_config(tmp_path)
    (tmp_path / "config.yml").write_text(yaml.safe_dump({"n_envs": 0}))
    with pytest.raises(ValueError, match="n_envs must be >= 1"):
        read_run_config(tmp_path)
    with pytest.raises(ValueError, match="--seed with --resume"):
        main(["--resume", str(tmp_path), "--seed", "1"])
    with pytest.raises(ValueError, match="--batched needs N >= 1"):
        main(["--batched", "0", "--test", "--run-dir", str(tmp_path / "unbatched")])
    with pytest.raises(FileNotFoundError, match="model file not found"):
        check_model_file(tmp_path / "model.zip")
    (tmp_path / "model.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="corrupt model file"):
        check_model_file(tmp_path / "model.zip")
    with zipfile.ZipFile(tmp_path / "model.zip", "w") as archive:
        archive.writestr("other", "x")
    with pytest.raises(ValueError, match="corrupt model file"):
        check_model_file(tmp_path / "model.zip")


def test_the_clearance_preset_fine_tunes_a_run_with_a_touch_margin_and_needs_one(test_run, tmp_path):
    preset = load_preset("clearance")
    assert preset.env.fidelity == "kinematic" and preset.imitation is None
    assert 0 < preset.env.touch_margin < preset.env.receiver_clearance
    run_dir = tmp_path / "clear"
    main(["--preset", "clearance", "--init-from", str(test_run), "--test", "--run-dir", str(run_dir), "--no-progress"])
    fine_tuned = read_run_config(run_dir)
    assert fine_tuned.init_from == str(test_run) and fine_tuned.env.touch_margin == preset.env.touch_margin
    assert (run_dir / "best_model.zip").is_file() and not (run_dir / "pretrained.zip").exists()
    with pytest.raises(ValueError, match="give --init-from"):
        main(["--preset", "clearance", "--test", "--run-dir", str(tmp_path / "from_nothing")])
    assert not (tmp_path / "from_nothing").exists()
