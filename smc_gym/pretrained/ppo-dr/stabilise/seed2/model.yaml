# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo-dr
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 2
normalized: true
selected: best
num_timesteps: 140000
mean_eval_return: 1965.0521240234375
reason: 'keep: best; the best mean evaluation return of the run''s 40 evaluations
  (trained to 802816 steps)'
trained_timesteps: 802816
wall_seconds: 428.5
segments:
- from_steps: 0
  to_steps: 802816
  wall_seconds: 428.5
