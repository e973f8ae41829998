# PPO against a disturbance adversary (ppo-rarl, RARL: Pinto et al. 2017) for SmcCartPole-square-v0.
# `python train/train.py --algo ppo-rarl --task square` reads this file; the resolved values are
# written to the run folder's config.yaml.
#
# The protagonist is the PPO of smc_gym/training/configs/ppo/square.yaml (every value is explained
# there) except the keys commented here: n_timesteps, ppo.learning_rate and the adversary section.
# Its training envs carry no random disturbance: the adversary chooses d at every control period,
# |d| <= the task's bound (0.4 m/s^2, the bound of the nominal 0.4 sin t), rewarded with minus the
# protagonist's reward (smc_gym/training/adversarial.py).
n_timesteps: 491520        # default --timesteps: the protagonist's steps, 24 rounds of 20480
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
  learning_rate: 3.0e-4     # constant: the players alternate learn() calls, and SB3's lin_ schedule
                            # would restart its decay at each call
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
adversary:                 # the disturbance adversary (smc_gym.training.adversarial)
  bound: null              # null: the task's own disturbance bound (disturbance_bound of the env)
  protagonist_steps: 20480 # protagonist steps per round (5 PPO updates of 8 x 512), adversary fixed
  adversary_steps: 8192    # adversary steps per round (2 updates), protagonist fixed: the adversary
                           # only has to find the protagonist's weak spot, a smaller problem, and
                           # 24 rounds keep a run near the ~10 min of the other shipped runs
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: 0.0      # std ~1 in [-1, 1]: the adversary starts by exploring the whole bound
  # ppo: not set: the protagonist's ppo section (with its constant learning rate)
