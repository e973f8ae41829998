# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-pos
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 2
normalized: true
observe: positions
frame_stack: 8
selected: best
num_timesteps: 600000
mean_eval_return: 1944.5775146484375
reason: 'keep: best; the best mean evaluation return of the run''s 12 evaluations
  (trained to 606208 steps)'
trained_timesteps: 606208
wall_seconds: 307.1
segments:
- from_steps: 0
  to_steps: 606208
  wall_seconds: 307.1
sha256:
  model.zip: 2704e5c5b13d44abaa7a244d4d6d5d3df0ae339f4a6a4c422c1ec93966c51c6b
  vecnormalize.npz: e4ce911e1cc603cbf62f925bf25aa763f551ae15220dab12e45b3699f87f3d5a
