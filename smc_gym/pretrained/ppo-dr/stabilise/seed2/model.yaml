# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo-dr
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 2
normalized: true
selected: best
num_timesteps: 140000
mean_eval_return: 1965.0521240234375
reason: 'keep: best; the best mean evaluation return of the run''s 40 evaluations
  (trained to 802816 steps)'
trained_timesteps: 802816
wall_seconds: 428.5
segments:
- from_steps: 0
  to_steps: 802816
  wall_seconds: 428.5
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 1b33998840f01802d2cb1c9dcb9e39fc325364b10e2c62145e02402c8fb8d2db
  vecnormalize.npz: ef5939a504e5eda624de2227e35b6b3aa839e862e3f0ec521f351d9ca856a189
