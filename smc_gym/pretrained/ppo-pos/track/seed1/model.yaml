# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-pos
sb3_class: PPO
task: track
env_id: SmcCartPole-track-v0
seed: 1
normalized: true
observe: positions
frame_stack: 8
selected: best
num_timesteps: 700000
mean_eval_return: 2931.53076171875
reason: 'keep: best; the best mean evaluation return of the run''s 14 evaluations
  (trained to 704512 steps)'
trained_timesteps: 704512
wall_seconds: 485.6
segments:
- from_steps: 0
  to_steps: 704512
  wall_seconds: 485.6
sha256:
  model.zip: fc956f262debd35b5504a1f1590d08d3e4010534fd1942951512498e504c3cc6
  vecnormalize.npz: fa80feff0e62cd877f27e622e6d33b7cba4a8f340cbacb80694143b9ffefa9ba
