# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: sac
sb3_class: SAC
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 1
normalized: true
selected: best
num_timesteps: 50000
mean_eval_return: 1973.8916015625
reason: 'keep: best; the best mean evaluation return of the run''s 6 evaluations (trained
  to 60000 steps)'
trained_timesteps: 60000
wall_seconds: 407.2
segments:
- from_steps: 0
  to_steps: 60000
  wall_seconds: 407.2
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 6132b6dfd341a0f30b62e48dd3cad28df2d95a19280ed3f30666554d1550de61
  vecnormalize.npz: 2bd79124d24366c21f91557c7a79d1f17d156a87bd9221bfe293ed01028c41d8
