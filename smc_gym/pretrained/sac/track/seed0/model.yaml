# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: sac
sb3_class: SAC
task: track
env_id: SmcCartPole-track-v0
seed: 0
normalized: true
selected: best
num_timesteps: 40000
mean_eval_return: 2971.052734375
reason: 'keep: best; the best mean evaluation return of the run''s 8 evaluations (trained
  to 80000 steps)'
trained_timesteps: 80000
wall_seconds: 532.2
segments:
- from_steps: 0
  to_steps: 80000
  wall_seconds: 532.2
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 2966044ecea533204a4b9df908a414771431347f9f2c3d1e2480bf3d7e981728
  vecnormalize.npz: ed77ea2f3bba8badf1fd17df63b62f6ab1eebc999ec15490c1226701cb67978e
