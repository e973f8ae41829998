# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: sac
sb3_class: SAC
task: track
env_id: SmcCartPole-track-v0
seed: 1
normalized: true
selected: best
num_timesteps: 50000
mean_eval_return: 2942.47802734375
reason: 'keep: best; the best mean evaluation return of the run''s 8 evaluations (trained
  to 80000 steps)'
trained_timesteps: 80000
wall_seconds: 254.5
segments:
- from_steps: 0
  to_steps: 80000
  wall_seconds: 254.5
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: a17463022a74d011754c676a70ed5bad35e7b97810621523d9937b85473ccbb9
  vecnormalize.npz: 503187c2e62934480f4d71ff76589187411dfaaf9d3b02d57ecdff7cd3339c26
