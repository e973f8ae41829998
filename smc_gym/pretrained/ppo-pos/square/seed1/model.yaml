# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-pos
sb3_class: PPO
task: square
env_id: SmcCartPole-square-v0
seed: 1
normalized: true
observe: positions
frame_stack: 8
selected: best
num_timesteps: 550000
mean_eval_return: 5524.02099609375
reason: 'keep: best; the best mean evaluation return of the run''s 12 evaluations
  (trained to 602112 steps)'
trained_timesteps: 602112
wall_seconds: 681.2
segments:
- from_steps: 0
  to_steps: 602112
  wall_seconds: 681.2
sha256:
  model.zip: 4c775db44fec534f5582b7490f308c0583e5a98444c4f540235b0ceac1957edc
  vecnormalize.npz: 403e0a02d838b2bac49953b526f079f1324e9e9c98becc57e9444b50f16ee6ae
