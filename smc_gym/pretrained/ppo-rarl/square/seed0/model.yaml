# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-rarl
sb3_class: PPO
task: square
env_id: SmcCartPole-square-v0
seed: 0
normalized: true
selected: best
num_timesteps: 475000
mean_eval_return: 5617.21923828125
reason: 'keep: best; the best mean evaluation return of the run''s 19 evaluations
  (trained to 491520 steps)'
adversary:
  bound: 0.4
  trained_timesteps: 196608
  folder: adversary
trained_timesteps: 491520
wall_seconds: 974.3
segments:
- from_steps: 0
  to_steps: 491520
  wall_seconds: 974.3
sha256:
  model.zip: 663ef1ea02789515a2696b82d738857bc23bf9bf4783b6a9bb398ed7310afcda
  vecnormalize.npz: 5e7f82fe394edff71a564f682f0da6657d5a17a226c08be304bebb43a80fd9ba
