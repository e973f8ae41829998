# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo
sb3_class: PPO
task: square
env_id: SmcCartPole-square-v0
seed: 1
normalized: true
selected: best
num_timesteps: 575000
mean_eval_return: 5591.5146484375
reason: 'keep: best; the best mean evaluation return of the run''s 24 evaluations
  (trained to 602112 steps)'
trained_timesteps: 602112
wall_seconds: 672.8
segments:
- from_steps: 0
  to_steps: 602112
  wall_seconds: 672.8
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: e78e4923410faacd4111d2f134e8c93ecb77754890ea8191beb7c4cf539008f2
  vecnormalize.npz: 82d6a5b5ebc5607da726e9370d416a9f7bf15f435aaa936210e1cb04077b59c3
