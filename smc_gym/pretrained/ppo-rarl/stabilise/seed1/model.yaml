# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-rarl
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 1
normalized: true
selected: best
num_timesteps: 120000
mean_eval_return: 1965.4254150390625
reason: 'keep: best; the best mean evaluation return of the run''s 24 evaluations
  (trained to 491520 steps)'
adversary:
  bound: 0.4
  trained_timesteps: 163840
  folder: adversary
trained_timesteps: 491520
wall_seconds: 763.1
segments:
- from_steps: 0
  to_steps: 491520
  wall_seconds: 763.1
sha256:
  model.zip: 38948ec102f84b142dc0dba99db73174e707678b54554cfb4720e78a51a5f205
  vecnormalize.npz: 464af5a23abe7edcd0145d09ac488a370df0522a402f7f0ef4734809b8150c81
