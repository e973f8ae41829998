# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo-dr
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 1
normalized: true
selected: best
num_timesteps: 160000
mean_eval_return: 1950.392578125
reason: 'keep: best; the best mean evaluation return of the run''s 40 evaluations
  (trained to 802816 steps)'
trained_timesteps: 802816
wall_seconds: 411.9
segments:
- from_steps: 0
  to_steps: 802816
  wall_seconds: 411.9
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 2f132cc8c86fd5a23782460b5d17a73b91793698021afecf851bb9862fb7d6ea
  vecnormalize.npz: e735544b2fa92922662078273aecebcbdca34bbcf2ff348468b6542501dd55e9
