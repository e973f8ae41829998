# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
# Trained with `python train/ppo.py --task track --seed 0` (command.txt) before train/train.py existed; the wall time is the whole command's, measured then on this machine.
algo: ppo
sb3_class: PPO
task: track
env_id: SmcCartPole-track-v0
seed: 0
normalized: true
selected: last
num_timesteps: 1007616
reason: 'keep: last; the final model of the run'
trained_timesteps: 1007616
wall_seconds: 269.0
segments:
- from_steps: 0
  to_steps: 1007616
  wall_seconds: 269.0
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 92ea369fa8e1106e683bd9f45722171b93c8768a1b450349bf4f686811cbc7d3
  vecnormalize.npz: b5669021f910b944ad8547af10a6ea27eabde38b980c89d362df744c34657209
