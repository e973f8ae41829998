# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo-dr
sb3_class: PPO
task: square
env_id: SmcCartPole-square-v0
seed: 0
normalized: true
selected: best
num_timesteps: 350000
mean_eval_return: 5710.1318359375
reason: 'keep: best; the best mean evaluation return of the run''s 24 evaluations
  (trained to 602112 steps)'
trained_timesteps: 602112
wall_seconds: 616.7
segments:
- from_steps: 0
  to_steps: 602112
  wall_seconds: 616.7
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: cf0d3e090905054871e993cac3efb971e488fab069e9467f77e10eeb685c6630
  vecnormalize.npz: 7aafc7aec6624390b1929ad34d0fb83237565fd145355b56f84c1d81486f7179
