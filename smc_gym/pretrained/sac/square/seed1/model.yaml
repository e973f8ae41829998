# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: sac
sb3_class: SAC
task: square
env_id: SmcCartPole-square-v0
seed: 1
normalized: true
selected: best
num_timesteps: 56000
mean_eval_return: 5523.544921875
reason: 'keep: best; the best mean evaluation return of the run''s 5 evaluations (trained
  to 70016 steps)'
trained_timesteps: 70016
wall_seconds: 197.0
segments:
- from_steps: 0
  to_steps: 70016
  wall_seconds: 197.0
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: d122691fe0622d4c17002bc5ba5a877b3d94d583e59ba499da1a76cbdcc6725f
  vecnormalize.npz: 23111fbd96be609f0a6517520d1793fa5536c00bf5d419d97e11cefb470d26c6
