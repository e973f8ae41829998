# Resolved configuration of the run in this folder (from track.yaml and the command line).
algo: ppo-rarl
task: track
env_id: SmcCartPole-track-v0
seed: 2
vec: native
n_timesteps: 589824
n_envs: 16
policy: MlpPolicy
policy_kwargs:
  net_arch:
  - 64
  - 64
  log_std_init: -0.5
ppo:
  n_steps: 512
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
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
  horizon: 10.0
  initial_state_low:
  - -0.6
  - -0.5
  - -2.0
  - -0.5
  initial_state_high:
  - 0.6
  - 0.5
  - 2.0
  - 1.0
eval_env_kwargs: {}
eval:
  n_episodes: 20
  freq: 20000
checkpoint_freq: 100000
keep: last
adversary:
  bound: null
  protagonist_steps: 24576
  adversary_steps: 8192
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: 0.0
  ppo:
    n_steps: 512
    batch_size: 512
    n_epochs: 10
    gamma: 0.99
    gae_lambda: 0.95
    learning_rate: 0.0003
    clip_range: 0.2
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
frame_stack: 1
