"""The warm start: the corridor servo, its demonstrations, cloning, and the frozen actor."""

import numpy as np
import pytest
import torch
from gymnasium.wrappers import TimeLimit
from stable_baselines3 import PPO

from handover_drake.control.servos import CorridorServo, StraightLineServo
from handover_drake.grasp.target_refinement import approach_direction
from handover_drake.rl.envs.handover_env import HandoverEnv
from handover_drake.rl.envs.registration import MAX_EPISODE_STEPS
from handover_drake.rl.imitation import (
    FreezeActor,
    actor_parameters,
    clone_into,
    collect_demonstrations,
)


def _episode(env, act, seed):
    observation, info = env.reset(seed=seed)
    for _ in range(MAX_EPISODE_STEPS):
        observation, _, terminated, truncated, info = env.step(act(observation, info["topology"]))
        if terminated or truncated:
            break
    return info


def test_corridor_servo_goes_round_to_the_pre_approach_point_then_straight_in():
    servo = CorridorServo(back=0.1, radius=0.01, gain=1.0)
    u = approach_direction("card")
    beside = np.r_[np.cross(u, [0.0, 0.0, 1.0]) * 0.1, np.zeros(4)]
    np.testing.assert_allclose(servo.goal(beside[:3], "wt"), 0.1 * u)
    on_corridor = np.r_[0.05 * u, np.zeros(4)]
    np.testing.assert_allclose(servo.goal(on_corridor[:3], "wt"), np.zeros(3))
    assert servo.act(on_corridor, "wt")[:3] @ u < 0  # heading in, toward the target


def test_corridor_servo_hands_over_the_card_where_the_straight_line_touches():
    # The straight-line servo (test_env's terminate-on-contact test) touches the card's
    # receiver within the first seeds; the corridor servo does not.
    env = HandoverEnv(topologies=("wt",), terminate_on_success=True, terminate_on_contact=True)
    straight = [_episode(env, lambda o, t: StraightLineServo(gain=1.0).act(o), s)["status"] for s in range(3)]
    corridor = [_episode(env, CorridorServo().act, s)["status"] for s in range(3)]
    assert "FAILURE_HUMAN_CONTACT" in straight
    assert corridor.count("SUCCESS") >= 2 and "FAILURE_HUMAN_CONTACT" not in corridor


def test_demonstrations_and_cloning_fit_the_expert():
    env = TimeLimit(HandoverEnv(topologies=("wc", "wt")), 30)
    observations, actions = collect_demonstrations(env, episodes=4, seed=0, progress=False)
    assert observations.shape[1:] == (7,) and actions.shape == (len(observations), 6)
    assert np.all(np.abs(actions) <= 1.0)
    model = PPO("MlpPolicy", env, policy_kwargs={"net_arch": [32, 32]}, seed=0, device="cpu")
    x = torch.as_tensor(observations / np.maximum(observations.std(0), 1e-3))

    def mse():
        with torch.no_grad():
            return float(((model.policy.get_distribution(x).distribution.mean - torch.as_tensor(actions)) ** 2).mean())

    before = mse()
    clone_into(model.policy, x.numpy(), actions, epochs=40, batch_size=64, learning_rate=3e-3)
    assert mse() < 0.5 * before
    with pytest.raises(ValueError, match="episodes"):
        collect_demonstrations(env, episodes=0, seed=0)


def test_freeze_actor_trains_the_critic_only():
    env = TimeLimit(HandoverEnv(topologies=("wc",)), 20)
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=2, policy_kwargs={"net_arch": [16, 16]},
                seed=0, device="cpu")
    actor = [p.detach().clone() for p in actor_parameters(model.policy)]
    critic = [p.detach().clone() for p in model.policy.value_net.parameters()]
    model.learn(128, callback=FreezeActor(steps=10_000))
    assert all(torch.equal(a, p) for a, p in zip(actor, actor_parameters(model.policy)))
    assert not all(torch.equal(c, p) for c, p in zip(critic, model.policy.value_net.parameters()))
