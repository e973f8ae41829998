# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: sac
sb3_class: SAC
task: track
env_id: SmcCartPole-track-v0
seed: 2
normalized: true
selected: best
num_timesteps: 70000
mean_eval_return: 2943.36328125
reason: 'keep: best; the best mean evaluation return of the run''s 8 evaluations (trained
  to 80000 steps)'
trained_timesteps: 80000
wall_seconds: 366.5
segments:
- from_steps: 0
  to_steps: 80000
  wall_seconds: 366.5
