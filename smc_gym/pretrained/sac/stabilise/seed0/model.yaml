# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: sac
sb3_class: SAC
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 0
normalized: true
selected: best
num_timesteps: 50000
mean_eval_return: 1965.2738037109375
reason: 'keep: best; the best mean evaluation return of the run''s 6 evaluations (trained
  to 60000 steps)'
trained_timesteps: 60000
wall_seconds: 374.6
segments:
- from_steps: 0
  to_steps: 60000
  wall_seconds: 374.6
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 3625d83caab9d0162a07931cfa2a47105358d8931f61cd1ac98051b8c1b89b48
  vecnormalize.npz: ed24ce8d411896c4af11102fdae57d2f971622e0987ec11b4a6d51211534041a
