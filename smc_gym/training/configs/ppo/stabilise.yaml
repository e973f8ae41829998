# PPO hyperparameters for SmcCartPole-stabilise-v0 (RL Zoo style: one file per algorithm and task).
# `python train/train.py --algo ppo --task stabilise` reads this file; the resolved values
# (after command-line overrides) are written to the run folder's config.yaml.
#
# Why these values: the reward is in [0, 1] per step and 0 once the pole falls,
# so a return of ~2000 (20 s at dt = 0.01 s) means "upright and centred the whole
# episode". gamma = 0.99 looks ~1 s ahead, long enough to see a fall coming.
# Starts are rare (one per 2000 steps per env) and the hard ones (the corners of
# the initial-state box: |theta| ~ 0.4-0.5 rad leaning away from the side the cart
# must go) rarer still: trial runs on the plain task learnt them and forgot them
# after ~300k steps (49/50 held-out seeds). So the training envs start from a box
# wider than the task's (theta +-0.6 rad, theta_dot +-0.5 rad/s, x +-2 m,
# x_dot +-0.5 m/s against +-0.5, +-0.2, +-1, +-0.2) and are cut to 10 s (horizon: 10;
# truncation is bootstrapped), so every corner of the task's box is inside the
# training data and seen often; evaluation is on the nominal 20 s task. 16 envs
# and 512-sample minibatches (8192 samples per update) make the updates steadier.
# Observations are error coordinates with very different scales (rad, m/s), so
# VecNormalize normalises them; the reward is normalised too (returns ~100 under
# gamma = 0.99 would otherwise dominate the value loss).
n_timesteps: 800000        # default --timesteps
n_envs: 16                 # training envs, seeded seed .. seed + n_envs - 1
policy: MlpPolicy
policy_kwargs:
  net_arch: [64, 64]       # actor and critic each; keeps model.zip < 1 MB
  log_std_init: -0.5       # initial action std ~0.6 (action box is [-1, 1])
ppo:                       # keyword arguments of stable_baselines3.PPO
  n_steps: 512             # per env and rollout: 16 x 512 = 8192 samples per update
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3.0e-4 # linear decay from 3e-4 to 0 over the run (steadier end of training)
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
normalize:                 # VecNormalize keyword arguments; `normalize: null` disables it
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0
  gamma: 0.99              # reward-normalisation discount, = ppo.gamma
env_kwargs:                # training envs: gym.make(env_id, **env_kwargs)
  horizon: 10.0            # s: short episodes, more starts from the initial-state box
  initial_state_low: [-0.6, -0.5, -2.0, -0.5]   # [theta rad, theta_dot rad/s, x m, x_dot m/s]
  initial_state_high: [0.6, 0.5, 2.0, 0.5]
eval_env_kwargs: {}        # EvalCallback envs: the nominal task
eval:
  n_episodes: 20           # one episode per eval env, env i seeded 10_000 + i
  freq: 20000              # total training steps between evaluations
checkpoint_freq: 100000    # total training steps between checkpoints
keep: best                 # model.zip = the model with the best mean evaluation return (or `last`)
