# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-rarl
sb3_class: PPO
task: track
env_id: SmcCartPole-track-v0
seed: 2
normalized: true
selected: last
num_timesteps: 589824
reason: 'keep: last; the final model of the run'
adversary:
  bound: 0.4
  trained_timesteps: 196608
  folder: adversary
trained_timesteps: 589824
wall_seconds: 874.3
segments:
- from_steps: 0
  to_steps: 589824
  wall_seconds: 874.3
sha256:
  model.zip: 8282979a4970af0579470b125fadb87e5cfb3afb37bc53106400ad49825b4a3c
  vecnormalize.npz: d85b664ebede04b791ee573070a79b41933c065ec88fa62e688298995bf873c1
