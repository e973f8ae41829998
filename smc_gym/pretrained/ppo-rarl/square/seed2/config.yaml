# Resolved configuration of the run in this folder (from square.yaml and the command line).
algo: ppo-rarl
task: square
env_id: SmcCartPole-square-v0
seed: 2
vec: native
n_timesteps: 491520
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
  - -0.5
  - -0.5
  - -3.0
  - -1.0
  initial_state_high:
  - 0.5
  - 0.5
  - 7.0
  - 1.0
eval_env_kwargs: {}
eval:
  n_episodes: 10
  freq: 25000
checkpoint_freq: 100000
keep: best
adversary:
  bound: null
  protagonist_steps: 20480
  adversary_steps: 8192
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: 0.0
  ppo:
    n_steps: 512
    batch_size: 256
    n_epochs: 10
    gamma: 0.99
    gae_lambda: 0.95
    learning_rate: 0.0003
    clip_range: 0.2
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
frame_stack: 1
