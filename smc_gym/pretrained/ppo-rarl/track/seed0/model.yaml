# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-rarl
sb3_class: PPO
task: track
env_id: SmcCartPole-track-v0
seed: 0
normalized: true
selected: last
num_timesteps: 589824
reason: 'keep: last; the final model of the run'
adversary:
  bound: 0.4
  trained_timesteps: 196608
  folder: adversary
trained_timesteps: 589824
wall_seconds: 641.6
segments:
- from_steps: 0
  to_steps: 589824
  wall_seconds: 641.6
sha256:
  model.zip: e8213331551df10a9175b19e34330ea68f88ff12357d9b92dd68dec1e0940a27
  vecnormalize.npz: de916194f12841d9645ac60c35934affad90bcd452133680f25da6cd5080eec7
