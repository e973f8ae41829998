# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo
sb3_class: PPO
task: track
env_id: SmcCartPole-track-v0
seed: 1
normalized: true
selected: last
num_timesteps: 1007616
reason: 'keep: last; the final model of the run'
trained_timesteps: 1007616
wall_seconds: 567.5
segments:
- from_steps: 0
  to_steps: 1007616
  wall_seconds: 567.5
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 8459d5264e29f39ece03cf99fe5488a2b66b417bd11f05f21b1ee6a4e9c535c4
  vecnormalize.npz: 0841cc5c907f954767971089c24ba820b32a2c485ec68efe422b1753e46056f1
