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
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 88fa25e98f87d9ca8d70ce656840fff07c25e25d92aaa1dafcd9b78e84a0a6c3
  vecnormalize.npz: c1ed9ab2d3b66ee27db39164252237989a68ca6567cc373a1455f53e72746ac2
