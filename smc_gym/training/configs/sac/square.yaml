# SAC hyperparameters for SmcCartPole-square-v0 (RL Zoo style: one file per algorithm and task).
# `python train/train.py --algo sac --task square` reads this file; the resolved values
# (after command-line overrides) are written to the run folder's config.yaml.
#
# Why these values: the episode is 60 s (6000 steps) and the reference jumps by
# 4 m at t = 20 s and 40 s; in error coordinates a jump looks like an episode
# starting 4 m off the reference. The training envs are those of the PPO config
# (train/configs/ppo/square.yaml: why there): 10 s episodes starting anywhere in a
# cart error of [-5, 5] m, so a large-error transient comes every 1000 steps per
# env; evaluation is on the nominal 60 s task with its jumps. A trial run (seed 0,
# these values) reached the horizon on 20/20 held-out seeds at 50k, 100k and 150k
# steps (mean return 5592, 5211, 5700; the shipped PPO's best evaluation: 5696):
# 70k steps, evaluated every 14k (an evaluation plays 10 x 6000 steps: ~30 s on
# the shared machine).
#
# Starting point: RL Zoo's tuned SAC for the pybullet continuous-control tasks
# (rl_zoo3 hyperparams/sac.yml, HalfCheetahBulletEnv-v0 "pybullet-defaults", also
# used there for the inverted-pendulum swing-up): learning_rate 7.3e-4, batch 256,
# ent_coef auto, gamma 0.98, tau 0.02, buffer 300k. Changed here:
# - net_arch [64, 64] instead of [400, 300]: model.zip ~250 kB, and each gradient
#   step ~10x cheaper on one thread;
# - 4 training envs with 8 gradient steps per 8 env steps (32 transitions): a
#   replay ratio of 1/4 instead of 1, so that a run fits well inside 15 minutes
#   with two runs sharing this 2-core machine (trials: ~600 env steps/s alone,
#   ~300 with the machine shared, ~150 when the queue's two runs share it with
#   other jobs: the step counts below are set for that worst case);
# - learning_starts 5000 instead of 10000 (runs are 5x shorter than RL Zoo's 1M);
# - no gSDE: plain Gaussian exploration learnt every task in the trials.
# gamma 0.98 looks ~0.5 s ahead, enough to see a fall coming (a fall takes < 1 s).
# Observations are error coordinates with very different scales (rad, m/s), so
# VecNormalize normalises them; rewards are not normalised (off-policy: a replay
# buffer of rewards under changing statistics would drift; RL Zoo does the same).
# keep: best, because SAC's evaluation return swings between evaluations (a trial
# on stabilise: 1747 at 40k steps, 728 at 60k, 1906 at 80k) while the horizon rate
# stays high: the best evaluation is the steadiest model.
n_timesteps: 70000         # default --timesteps
n_envs: 4                  # training envs, seeded seed .. seed + 3
policy: MlpPolicy
policy_kwargs:
  net_arch: [64, 64]       # actor and each of the two critics; keeps model.zip < 1 MB
sac:                       # keyword arguments of stable_baselines3.SAC
  learning_rate: 7.3e-4    # RL Zoo pybullet-defaults
  buffer_size: 300000      # every transition of the run stays in the buffer (never saved: not shipped)
  batch_size: 256
  learning_starts: 5000    # random actions first: a spread of states before the first update
  ent_coef: auto           # entropy temperature learnt towards the target entropy -dim(action) = -1
  gamma: 0.98
  tau: 0.02                # soft target update rate
  train_freq: 8            # env steps (of all 4 envs: 32 transitions) between training phases
  gradient_steps: 8        # gradient steps per training phase: replay ratio 8 / 32 = 1/4
normalize:                 # VecNormalize keyword arguments; `normalize: null` disables it
  norm_obs: true
  norm_reward: false
  clip_obs: 10.0
env_kwargs:                # training envs: gym.make(env_id, **env_kwargs)
  horizon: 10.0            # s: short episodes, so many start far from the reference
  initial_state_low: [-0.5, -0.5, -3.0, -1.0]   # [theta rad, theta_dot rad/s, x m, x_dot m/s]
  initial_state_high: [0.5, 0.5, 7.0, 1.0]
eval_env_kwargs: {}        # evaluation envs: the nominal task
eval:
  n_episodes: 10           # one episode per eval env, env i seeded 10_000 + i
  freq: 14000              # total training steps between evaluations (5 per run)
checkpoint_freq: 50000     # total training steps between checkpoints
keep: best                 # model.zip = the model with the best mean evaluation return (or `last`)
