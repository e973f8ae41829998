# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo-dr
sb3_class: PPO
task: square
env_id: SmcCartPole-square-v0
seed: 1
normalized: true
selected: best
num_timesteps: 300000
mean_eval_return: 5702.2734375
reason: 'keep: best; the best mean evaluation return of the run''s 24 evaluations
  (trained to 602112 steps)'
trained_timesteps: 602112
wall_seconds: 535.6
segments:
- from_steps: 0
  to_steps: 602112
  wall_seconds: 535.6
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 98a8f31db41032d4bc1323d57945d4c952fdc3de942be61154069f1ec61d7341
  vecnormalize.npz: f1f7dd762883a113f9b60e150ca8ee7f333edb9e1885aa0828396d2a50d8438e
