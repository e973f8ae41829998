# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo-dr
sb3_class: PPO
task: track
env_id: SmcCartPole-track-v0
seed: 2
normalized: true
selected: last
num_timesteps: 1007616
reason: 'keep: last; the final model of the run'
trained_timesteps: 1007616
wall_seconds: 636.6
segments:
- from_steps: 0
  to_steps: 1007616
  wall_seconds: 636.6
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: a1183b1a41b781638c0bcbce93d6bc58c4f8a760353bb631600a3d4b143b6112
  vecnormalize.npz: 461fc08b7510dc83a612012fab569e539f92681e3cfc336f73cc7b83684cd12a
