# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-pos
sb3_class: PPO
task: square
env_id: SmcCartPole-square-v0
seed: 0
normalized: true
observe: positions
frame_stack: 8
selected: best
num_timesteps: 600000
mean_eval_return: 5654.9892578125
reason: 'keep: best; the best mean evaluation return of the run''s 12 evaluations
  (trained to 602112 steps)'
trained_timesteps: 602112
wall_seconds: 603.2
segments:
- from_steps: 0
  to_steps: 602112
  wall_seconds: 603.2
sha256:
  model.zip: b12ff6f934e71dbc9580519909d7da0016b3e19979ac3793038d33ee84084155
  vecnormalize.npz: 38d858664f1b3c7e4f0080d41a6823656fa303f0431b0fc9b3d441ce81570026
