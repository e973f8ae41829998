# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo-dr
sb3_class: PPO
task: track
env_id: SmcCartPole-track-v0
seed: 0
normalized: true
selected: last
num_timesteps: 1007616
reason: 'keep: last; the final model of the run'
trained_timesteps: 1007616
wall_seconds: 692.7
segments:
- from_steps: 0
  to_steps: 1007616
  wall_seconds: 692.7
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: badcf0d7692c816ec0a229e649458007eef007eb6234eb3c5d176dcf031e80d9
  vecnormalize.npz: 36734504c70eb8038d4c79c16e1f00b6ba3b6bfc76f486487721dc8ffea727f8
