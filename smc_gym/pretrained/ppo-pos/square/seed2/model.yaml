# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-pos
sb3_class: PPO
task: square
env_id: SmcCartPole-square-v0
seed: 2
normalized: true
observe: positions
frame_stack: 8
selected: best
num_timesteps: 600000
mean_eval_return: 5566.8740234375
reason: 'keep: best; the best mean evaluation return of the run''s 12 evaluations
  (trained to 602112 steps)'
trained_timesteps: 602112
wall_seconds: 308.6
segments:
- from_steps: 0
  to_steps: 602112
  wall_seconds: 308.6
sha256:
  model.zip: ad8dffcd468f2712dd6c59090855a9ecff20a606a5618b195d7368a97aabc3ad
  vecnormalize.npz: 9301906099daabdeab33a4db2a985bb91fcd982b4bfda1095008879039915068
