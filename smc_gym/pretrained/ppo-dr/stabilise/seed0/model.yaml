# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo-dr
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 0
normalized: true
selected: best
num_timesteps: 140000
mean_eval_return: 1938.510009765625
reason: 'keep: best; the best mean evaluation return of the run''s 40 evaluations
  (trained to 802816 steps)'
trained_timesteps: 802816
wall_seconds: 527.9
segments:
- from_steps: 0
  to_steps: 802816
  wall_seconds: 527.9
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 62add316f49ce6a4798d76da4176dced018b0b27b5453567845b9fa33adcb9fc
  vecnormalize.npz: de2310fd0fd8c30aa175416be13b072220227592e1fcdac5a713223d6cd629a1
