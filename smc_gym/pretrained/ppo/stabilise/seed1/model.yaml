# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 1
normalized: true
selected: best
num_timesteps: 780000
mean_eval_return: 1957.13671875
reason: 'keep: best; the best mean evaluation return of the run''s 40 evaluations
  (trained to 802816 steps)'
trained_timesteps: 802816
wall_seconds: 257.0
segments:
- from_steps: 0
  to_steps: 802816
  wall_seconds: 257.0
