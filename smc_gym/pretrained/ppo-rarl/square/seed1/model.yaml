# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-rarl
sb3_class: PPO
task: square
env_id: SmcCartPole-square-v0
seed: 1
normalized: true
selected: best
num_timesteps: 425000
mean_eval_return: 5628.58740234375
reason: 'keep: best; the best mean evaluation return of the run''s 19 evaluations
  (trained to 491520 steps)'
adversary:
  bound: 0.4
  trained_timesteps: 196608
  folder: adversary
trained_timesteps: 491520
wall_seconds: 1240.1
segments:
- from_steps: 0
  to_steps: 491520
  wall_seconds: 1240.1
sha256:
  model.zip: e8681b05c371fb0620f0d5710b4c7382455d0f7f744778286ef5a0d9622feca6
  vecnormalize.npz: 5b78231654938bebe9012dbb2adf05fd53044155243c5d16d61db11f230ca843
