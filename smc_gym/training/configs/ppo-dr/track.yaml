# Domain-randomised PPO (ppo-dr) hyperparameters for SmcCartPole-track-v0.
# `python train/train.py --algo ppo-dr --task track` reads this file; the resolved
# values are written to the run folder's config.yaml.
#
# ppo-dr is PPO trained on perturbed plants and random bounded disturbances:
# domain randomisation, RL's own answer to robustness, the natural opponent of
# the adaptive sliding-mode controller in the robustness study. It is this
# config, not code: everything is the PPO config (train/configs/ppo/track.yaml;
# every value is explained there) except the training envs' env_kwargs, which add
#   param_noise: 0.3      m_p, m_c and L of the true plant each scaled by an
#                         independent U(0.7, 1.3) at every reset (the evaluation
#                         scenario `mismatch` uses 0.2: training covers it);
#   disturbance: noise    the bounded smooth noise (|d| <= 0.4, a new random
#                         sum of sinusoids at every reset) instead of 0.4 sin t,
#                         so the policy cannot learn one disturbance by heart.
# Not randomised: the noise's amplitude (bound), sensor noise and action
# delay. The env has them now (disturbance={"kind": "noise", "bound": ...},
# obs_noise, action_delay), but as one fixed setting per env, not a draw per
# episode; the shipped ppo-dr checkpoints were trained without them, so the
# robustness sweeps of those settings test ppo-dr outside its training
# conditions, as they do PPO.
# Evaluation (eval_env_kwargs: {}) is on the nominal task, as for PPO, so the
# learning curves of ppo and ppo-dr are on the same episodes.
n_timesteps: 1000000       # default --timesteps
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
  param_noise: 0.3         # plant randomisation: m_p, m_c, L x U(0.7, 1.3) per reset
  disturbance: noise       # bounded random noise, |d| <= 0.4, new realisation per reset
  horizon: 10.0            # s: short episodes, more starts from the initial-state box
  initial_state_low: [-0.6, -0.5, -2.0, -0.5]   # [theta rad, theta_dot rad/s, x m, x_dot m/s]
  initial_state_high: [0.6, 0.5, 2.0, 1.0]
eval_env_kwargs: {}        # EvalCallback envs: the nominal task
eval:
  n_episodes: 20           # one episode per eval env, env i seeded 10_000 + i
  freq: 20000              # total training steps between evaluations
checkpoint_freq: 100000    # total training steps between checkpoints
keep: last                 # model.zip = the final model (or `best`: the best mean evaluation return)
