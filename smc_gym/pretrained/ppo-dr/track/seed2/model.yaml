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
