# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-pos
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 1
normalized: true
observe: positions
frame_stack: 8
selected: best
num_timesteps: 550000
mean_eval_return: 1881.766357421875
reason: 'keep: best; the best mean evaluation return of the run''s 12 evaluations
  (trained to 606208 steps)'
trained_timesteps: 606208
wall_seconds: 377.4
segments:
- from_steps: 0
  to_steps: 606208
  wall_seconds: 377.4
sha256:
  model.zip: 7f4c70adde90e828188a56a5f1c12509c65064350353c29a7e4cf0736b1c38f1
  vecnormalize.npz: 94d6e031f03ec9b962c06c8186026a349e69dc065356fe0221a5fa3c883429cc
