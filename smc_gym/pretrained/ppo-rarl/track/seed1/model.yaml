# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-rarl
sb3_class: PPO
task: track
env_id: SmcCartPole-track-v0
seed: 1
normalized: true
selected: last
num_timesteps: 589824
reason: 'keep: last; the final model of the run'
adversary:
  bound: 0.4
  trained_timesteps: 196608
  folder: adversary
trained_timesteps: 589824
wall_seconds: 1160.7
segments:
- from_steps: 0
  to_steps: 589824
  wall_seconds: 1160.7
sha256:
  model.zip: 7b426bfa1da9793c8e20b3d03e19f33fc74c1001c2123acb99cd8d59d3928626
  vecnormalize.npz: 9be63b9d44ae97f92afb99ad0fd7d3ddd10f8811d3d88522010e8eb33668948d
