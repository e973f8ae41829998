# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo
sb3_class: PPO
task: square
env_id: SmcCartPole-square-v0
seed: 2
normalized: true
selected: best
num_timesteps: 450000
mean_eval_return: 5684.75732421875
reason: 'keep: best; the best mean evaluation return of the run''s 24 evaluations
  (trained to 602112 steps)'
trained_timesteps: 602112
wall_seconds: 621.7
segments:
- from_steps: 0
  to_steps: 602112
  wall_seconds: 621.7
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 4483be4a8fd1559346f9f3d350886bfc59569305257c99dcf6be41f0b6d1ad8f
  vecnormalize.npz: 5bc374c128e868d10fe090d898c4ffb0d2c4f59a547fceca03f47e17039e0f44
