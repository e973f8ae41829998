# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: sac
sb3_class: SAC
task: square
env_id: SmcCartPole-square-v0
seed: 2
normalized: true
selected: best
num_timesteps: 70000
mean_eval_return: 5603.30615234375
reason: 'keep: best; the best mean evaluation return of the run''s 5 evaluations (trained
  to 70016 steps)'
trained_timesteps: 70016
wall_seconds: 271.7
segments:
- from_steps: 0
  to_steps: 70016
  wall_seconds: 271.7
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 6482b2f69bcecdc4b245e40479c2f930115e6d3fe65f29cb8dff1a719f4f5e8c
  vecnormalize.npz: e6fe09710bd128ee0d0d8af3c7d25e509afc8ae76a034abbdbf0e5de4534b746
