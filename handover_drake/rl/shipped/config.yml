env_id: HandoverDrake-v0
preset: default
policy: MlpPolicy
n_envs: 8
vec_env: dummy
n_eval_envs: 6
total_timesteps: 600000
total_episodes: 0
max_episode_steps: 100
learning_rate: 0.0001
n_steps: 128
batch_size: 256
n_epochs: 10
gamma: 0.98
gae_lambda: 0.95
clip_range: 0.2
ent_coef: 0.0
log_std_init: -2.0
net_arch: [64, 64]
normalize: true
env:
  fidelity: kinematic
  topologies: [wc, wh, wp, rc, rp, wt]
  alpha: 0.5
  distance_scale: 0.02
  angle_scale: 0.5
  terminate_on_success: false
  terminate_on_contact: true
  target_source: keypoints
  start_noise: 0.15
  near_start_fraction: 0.5
  arm_response: 0.5
  receiver_clearance: 0.002
  translation_scale: 0.01
  rotation_scale: 0.05
  slowdown_radius: 0.03
  scenario_text: '{}'
imitation:
  episodes: 600
  epochs: 30
  action_noise: 0.3
  learning_rate: 0.001
  freeze_actor_steps: 50000
checkpoint_freq: 50000
eval_freq: 50000
n_eval_episodes: 60
seed: 0
init_from: ''
