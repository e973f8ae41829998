# PPO on the measured positions (ppo-pos) for SmcCartPole-stabilise-v0.
# `python train/train.py --algo ppo-pos --task stabilise` reads this file; the resolved
# values are written to the run folder's config.yaml.
#
# ppo-pos is PPO on observe="positions": the policy sees only the measured pole
# angle and cart error [theta, x - x_d], never the velocities, so it needs a
# history: the last `frame_stack` (normalised) observations, SB3's VecFrameStack.
# Everything else is the PPO config (smc_gym/training/configs/ppo/stabilise.yaml; every
# value is explained there) except the keys commented here: frame_stack, the
# observe of both env sets, n_timesteps and eval.freq.
n_timesteps: 600000        # default --timesteps; shorter than ppo's for the time the shipped
                           # runs had: ~10 min wall each, two at a time on a loaded 2-core machine
                           # (a 100k-step probe took 94 s there)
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
  observe: positions       # the policy sees [theta, x - x_d] only
  horizon: 10.0            # s: short episodes, more starts from the initial-state box
  initial_state_low: [-0.6, -0.5, -2.0, -0.5]   # [theta rad, theta_dot rad/s, x m, x_dot m/s]
  initial_state_high: [0.6, 0.5, 2.0, 0.5]
eval_env_kwargs:           # EvalCallback envs: the nominal task, positions only
  observe: positions
eval:
  n_episodes: 20           # one episode per eval env, env i seeded 10_000 + i
  freq: 50000              # total training steps between evaluations (fewer than ppo's: each
                           # costs ~1 s of Python stepping, and the runs are short)
checkpoint_freq: 100000    # total training steps between checkpoints
keep: best                 # model.zip = the model with the best mean evaluation return (or `last`)
frame_stack: 8             # the policy sees the last 8 observations (80 ms at dt = 0.01 s):
                           # two give the velocities as differences; under sensor noise a
                           # least-squares slope over n samples has 12 / (n (n^2 - 1)) of the
                           # variance a plain difference's 2 has: n = 8 gives ~1/80 of it
                           # (the robustness study's obs_noise sweep), for 16 inputs
