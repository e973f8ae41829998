# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo-dr
sb3_class: PPO
task: track
env_id: SmcCartPole-track-v0
seed: 1
normalized: true
selected: last
num_timesteps: 1007616
reason: 'keep: last; the final model of the run'
trained_timesteps: 1007616
wall_seconds: 615.4
segments:
- from_steps: 0
  to_steps: 1007616
  wall_seconds: 615.4
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 75211226755b33eb0b01414577f69b29571dfa427cfa4f1454e2c2825b96530b
  vecnormalize.npz: 82996dc9866c614431082d4d3d1d00c29c005b35cf619a9f3bdaa19151b0cedd
