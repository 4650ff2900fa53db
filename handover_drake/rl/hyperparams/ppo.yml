# PPO presets keyed by env id (rl-baselines3-zoo style); `python -m handover_drake.train --preset NAME`.
# Read as handover_drake.rl.config.TrainConfig (typed: an unknown key is an error); `env` is a
# handover_drake.rl.env_config.HandoverEnvConfig, `imitation` an ImitationConfig or null.
# A preset's keys override `default`'s. `total_episodes` (if given) sets the budget in
# episodes: total_timesteps = total_episodes * max_episode_steps (training episodes run to
# the step limit, see handover_drake.rl.envs.handover_env). Callback frequencies are in env
# steps of all envs together (rl/training.py divides them by n_envs for SB3).
# vec_env: subproc (SubprocVecEnv, one process per env), dummy (DummyVecEnv, every env in the
# training process) or batched (the envs as the slots of one HandoverDrakeBatched, stepped as
# arrays; kinematic only; `train --batched N`); n_eval_envs: the EvalCallback's envs (the same
# kind). n_steps is per env.
HandoverDrake-v0:
  default:
    # The shipped policy's preset: PPO starts from a behaviour-cloned corridor servo
    # (`imitation`) and fine-tunes on eq. 2 (distance in 2 cm units) with a small learning
    # rate and exploration noise (std 0.14), an episode ending at the first touch of the
    # hand as an evaluation trial does; a small network, large rollouts and batches, and a
    # horizon of about one approach (gamma 0.98, ~50 steps). What it gives: docs/RESULTS.md.
    policy: MlpPolicy
    # 8 envs in the training process (vec_env dummy), 128 steps each per rollout: the
    # kinematic step is cheap, and the policy's forward pass and SB3's bookkeeping per step
    # of all envs together cost as much again (benchmarks/train_speed.py measures it).
    n_envs: 8
    vec_env: dummy
    n_eval_envs: 6  # the 60 evaluation episodes, 10 per env
    total_timesteps: 600000
    learning_rate: 1.0e-4
    n_steps: 128
    # Minibatches of 512: 20 gradient steps per rollout rather than 40, PPO's updates (most of
    # its time on the batched env) half as long. Chosen on validation seeds (default preset,
    # `--batched 64`, seed 0; kinematic, 50 trials x 6, no shield): 99 % success, 1 % touching
    # against 95 % / 5 % with 256 (docs/results/speeds.md). The stages below that were not
    # retrained so keep 256.
    batch_size: 512
    n_epochs: 10
    gamma: 0.98
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    log_std_init: -2.0
    net_arch: [64, 64]
    normalize: true
    # Half the training episodes start in front of the hand (a start-state curriculum);
    # receivers whose target leaves the object less than 2 mm are redrawn (training only).
    env: {fidelity: kinematic, near_start_fraction: 0.5, terminate_on_contact: true, distance_scale: 0.02,
                 receiver_clearance: 0.002}
    # Warm start (handover_drake/rl/imitation.py): behaviour cloning of the corridor servo,
    # then PPO with the actor frozen for the first steps while the critic catches up.
    imitation: {episodes: 600, epochs: 30, action_noise: 0.3, learning_rate: 1.0e-3, freeze_actor_steps: 50000}
    checkpoint_freq: 50000
    eval_freq: 50000
    n_eval_episodes: 60
    seed: 0
  paper:
    # The paper (§3.3): learning rate 1.6e-6, batch size 32, 20,000 episodes.
    learning_rate: 1.6e-6
    batch_size: 32
    n_steps: 256
    log_std_init: 0.0
    gamma: 0.99
    total_episodes: 20000
    imitation: null  # PPO alone, as in the paper
    # eq. 2 read literally: d in metres, angles in radians (see control/handover_reward.py).
    env: {fidelity: kinematic, distance_scale: 1.0, angle_scale: 1.0}
    checkpoint_freq: 100000
    eval_freq: 100000
  dynamic:
    # Fine-tuning in the dynamic fidelity: `train --preset dynamic --init-from RUN` starts
    # from RUN's policy (a kinematic run; the networks must match) and trains on the
    # station's contact dynamics (the evaluation's scenario, rl.env_config.DYNAMIC_SCENARIO)
    # with a small learning rate; no curriculum starts (kinematic only).
    n_envs: 2  # the dynamic env is simulation-bound: one process per core
    vec_env: subproc
    n_eval_envs: 1
    total_timesteps: 60000
    learning_rate: 3.0e-5
    n_steps: 512
    batch_size: 256
    imitation: null
    env: {fidelity: dynamic, terminate_on_contact: true, distance_scale: 0.02, receiver_clearance: 0.002}
    checkpoint_freq: 10000
    eval_freq: 20000
    n_eval_episodes: 12
  clearance:
    # Fine-tuning a kinematic run (`train --preset clearance --init-from RUN`, e.g. the
    # shipped policy) to keep clear of the receiver's fingers without the clearance shield:
    # the hand counts as touched (eq. 2's n_c, and the episode ends) where the AR10 or the
    # object comes within `touch_margin` of it; receivers whose target leaves less room
    # than the margin plus 1 mm are redrawn. No behaviour cloning (it starts from a
    # policy); the curriculum starts stay.
    total_timesteps: 300000
    batch_size: 256
    imitation: null
    env: {fidelity: kinematic, near_start_fraction: 0.5, terminate_on_contact: true, distance_scale: 0.02,
                 receiver_clearance: 0.003, touch_margin: 0.002}
  following:
    # The following policy's first stage (issue 32, docs/receiver_motion.md): the shipped policy
    # fine-tuned to follow a receiver whose hand moves. It observes `pose_velocity` (the shipped
    # 7-D and the target's velocity): its network gains zero-initialised input columns, so it
    # starts as the shipped policy (rl/observation_widening.py). Each episode's motion is drawn
    # from every kind (`motion_mix`, static included), kinematic, keeping 2 mm clear of the hand
    # as `clearance` does; the curriculum starts stay. The twist carries the command with the
    # target's velocity (`follow_target`, control/twist_command.py): near the hand its steps
    # (1-3 mm) are slower than a drifting hand, so the policy alone cannot follow it.
    init_from: shipped
    total_timesteps: 150000
    batch_size: 256
    imitation: null
    env: {fidelity: kinematic, near_start_fraction: 0.5, terminate_on_contact: true, distance_scale: 0.02,
          receiver_clearance: 0.003, touch_margin: 0.002, observation: pose_velocity, follow_target: true,
          motion_mix: [static, reach, drift, hesitate, regrasp, mixed]}
  following_dynamic:
    # Its second stage: `following` fine-tuned in the dynamic fidelity (`train --preset
    # following_dynamic --init-from RUN`), shorter than `dynamic`; `train --pipeline ROOT --policy
    # following` runs both.
    n_envs: 2
    vec_env: subproc
    n_eval_envs: 1
    total_timesteps: 20000
    learning_rate: 3.0e-5
    n_steps: 512
    batch_size: 256
    imitation: null
    env: {fidelity: dynamic, terminate_on_contact: true, distance_scale: 0.02, receiver_clearance: 0.002,
          observation: pose_velocity, follow_target: true, motion_mix: [static, reach, drift, hesitate, regrasp,
                                                                          mixed]}
    checkpoint_freq: 5000
    eval_freq: 10000
    n_eval_episodes: 12
