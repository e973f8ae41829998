# Resolved configuration of the run in this folder (from square.yaml and the command line).
algo: ppo-pos
task: square
env_id: SmcCartPole-square-v0
seed: 1
vec: native
n_timesteps: 600000
n_envs: 8
policy: MlpPolicy
policy_kwargs:
  net_arch:
  - 64
  - 64
  log_std_init: -0.5
ppo:
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
normalize:
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0
  gamma: 0.99
env_kwargs:
  observe: positions
  horizon: 10.0
  initial_state_low:
  - -0.5
  - -0.5
  - -3.0
  - -1.0
  initial_state_high:
  - 0.5
  - 0.5
  - 7.0
  - 1.0
eval_env_kwargs:
  observe: positions
eval:
  n_episodes: 10
  freq: 50000
checkpoint_freq: 100000
keep: best
frame_stack: 8
