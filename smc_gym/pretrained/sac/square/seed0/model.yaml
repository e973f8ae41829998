# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: sac
sb3_class: SAC
task: square
env_id: SmcCartPole-square-v0
seed: 0
normalized: true
selected: best
num_timesteps: 42000
mean_eval_return: 5655.0869140625
reason: 'keep: best; the best mean evaluation return of the run''s 5 evaluations (trained
  to 70016 steps)'
trained_timesteps: 70016
wall_seconds: 500.9
segments:
- from_steps: 0
  to_steps: 70016
  wall_seconds: 500.9
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: cc93806345761e056ea2b6079df1bdbd664102f91d9c30eb6ac06e02e676d0fd
  vecnormalize.npz: 29b9f8d14e1846d0b569a873476dd0e50c40bc6037a7bbea1a30c54db1caffa9
