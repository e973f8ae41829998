# SAC hyperparameters for SmcCartPole-track-v0 (RL Zoo style: one file per algorithm and task).
# `python train/train.py --algo sac --task track` reads this file; the resolved values
# (after command-line overrides) are written to the run folder's config.yaml.
#
# Why these values: a return of ~3000 (30 s at dt = 0.01 s) means "upright and
# on the ramp the whole episode". The training envs are those of the PPO config
# (train/configs/ppo/track.yaml: why there): a start box wider than the task's,
# cart up to 1.5 m/s behind the ramp, 10 s episodes. A trial run (seed 0, these
# values) reached the horizon on 18/20 held-out seeds at 20k steps and 20/20 at
# 40k (mean return 2973 of ~3000): 80k steps.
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
n_timesteps: 80000         # default --timesteps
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
  horizon: 10.0            # s: short episodes, more starts from the initial-state box
  initial_state_low: [-0.6, -0.5, -2.0, -0.5]   # [theta rad, theta_dot rad/s, x m, x_dot m/s]
  initial_state_high: [0.6, 0.5, 2.0, 1.0]
eval_env_kwargs: {}        # evaluation envs: the nominal task
eval:
  n_episodes: 20           # one episode per eval env, env i seeded 10_000 + i
  freq: 10000              # total training steps between evaluations
checkpoint_freq: 50000     # total training steps between checkpoints
keep: best                 # model.zip = the model with the best mean evaluation return (or `last`)
