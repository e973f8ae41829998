# PPO hyperparameters for SmcCartPole-square-v0 (RL Zoo style: one file per algorithm and task).
# `python train/train.py --algo ppo --task square` reads this file; the resolved values
# (after command-line overrides) are written to the run folder's config.yaml.
#
# Why these values: the reward is in [0, 1] per step and 0 once the pole falls;
# the episode is 60 s (6000 steps) and the reference jumps by 4 m at t = 20 s and
# t = 40 s, so the observation x - x_d jumps by 4 m and the policy must carry the
# cart 4 m without letting the pole fall. The policy sees only error coordinates,
# so a jump looks exactly like an episode that starts 4 m off the reference.
# Training on the 60 s task itself shows a 4 m error twice per 6000 steps: too
# rarely; PPO learnt the jumps and then forgot them (falls at t ~ 20.8 s after
# ~250k steps in trial runs) or settled ~1 m off the reference. So the training
# envs here are the square task cut to 10 s episodes (horizon: 10, so no jump
# happens in training; truncation is bootstrapped) that start anywhere in a cart
# error of [-5, 5] m (x_d(0) = +2, so x in [-3, 7]): a large-error transient every
# 1000 steps per env. The evaluation envs are the nominal 60 s task with its jumps.
# gamma = 0.99 (~1 s ahead): 0.995 settled ~1 m off the reference in a trial run.
# Observations are error coordinates with very different scales (rad, m/s), so
# VecNormalize normalises them; the reward is normalised too (returns ~100 under
# gamma = 0.99 would otherwise dominate the value loss).
n_timesteps: 600000        # default --timesteps
n_envs: 8                  # training envs, seeded seed .. seed + n_envs - 1
policy: MlpPolicy
policy_kwargs:
  net_arch: [64, 64]       # actor and critic each; keeps model.zip < 1 MB
  log_std_init: -0.5       # initial action std ~0.6 (action box is [-1, 1])
ppo:                       # keyword arguments of stable_baselines3.PPO
  n_steps: 512             # per env and rollout: 8 x 512 = 4096 samples per update
  batch_size: 256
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
  horizon: 10.0            # s: short episodes, so many start far from the reference
  initial_state_low: [-0.5, -0.5, -3.0, -1.0]   # [theta rad, theta_dot rad/s, x m, x_dot m/s]
  initial_state_high: [0.5, 0.5, 7.0, 1.0]
eval_env_kwargs: {}        # EvalCallback envs: the nominal task
eval:
  n_episodes: 10           # one episode per eval env, env i seeded 10_000 + i
  freq: 25000              # total training steps between evaluations
checkpoint_freq: 100000    # total training steps between checkpoints
keep: best                 # model.zip = the model with the best mean evaluation return (or `last`)
