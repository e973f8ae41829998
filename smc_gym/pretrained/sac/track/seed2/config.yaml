# Resolved configuration of the run in this folder (from track.yaml and the command line).
algo: sac
task: track
env_id: SmcCartPole-track-v0
seed: 2
vec: native
n_timesteps: 80000
n_envs: 4
policy: MlpPolicy
policy_kwargs:
  net_arch:
  - 64
  - 64
sac:
  learning_rate: 0.00073
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  ent_coef: auto
  gamma: 0.98
  tau: 0.02
  train_freq: 8
  gradient_steps: 8
normalize:
  norm_obs: true
  norm_reward: false
  clip_obs: 10.0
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
  freq: 10000
checkpoint_freq: 50000
keep: best
