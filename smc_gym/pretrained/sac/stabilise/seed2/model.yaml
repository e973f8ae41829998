# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: sac
sb3_class: SAC
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 2
normalized: true
selected: best
num_timesteps: 60000
mean_eval_return: 1969.605224609375
reason: 'keep: best; the best mean evaluation return of the run''s 6 evaluations (trained
  to 60000 steps)'
trained_timesteps: 60000
wall_seconds: 259.9
segments:
- from_steps: 0
  to_steps: 60000
  wall_seconds: 259.9
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: b2c7843473835477a8ed37a06f72289bb44a0ebe37130091a1092bfaee01861b
  vecnormalize.npz: 74afdafdfa12ccc30c3e90368845f57af27ab8fb6c8a805c57dfe423fdbc044f
