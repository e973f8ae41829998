# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo-dr
sb3_class: PPO
task: square
env_id: SmcCartPole-square-v0
seed: 2
normalized: true
selected: best
num_timesteps: 375000
mean_eval_return: 5660.79833984375
reason: 'keep: best; the best mean evaluation return of the run''s 24 evaluations
  (trained to 602112 steps)'
trained_timesteps: 602112
wall_seconds: 474.4
segments:
- from_steps: 0
  to_steps: 602112
  wall_seconds: 474.4
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: c8411df20b07c2ab0e6b27aa0dd48d3b432024de9d5575fba4d24f85446b8eff
  vecnormalize.npz: 9daef1199e594bfd8e1f82187c9360078a324c14db56f862a8f3c50ff7759914
