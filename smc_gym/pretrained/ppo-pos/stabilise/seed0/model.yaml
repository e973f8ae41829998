# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-pos
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 0
normalized: true
observe: positions
frame_stack: 8
selected: best
num_timesteps: 550000
mean_eval_return: 1809.3101806640625
reason: 'keep: best; the best mean evaluation return of the run''s 12 evaluations
  (trained to 606208 steps)'
trained_timesteps: 606208
wall_seconds: 430.8
segments:
- from_steps: 0
  to_steps: 606208
  wall_seconds: 430.8
sha256:
  model.zip: de0976438059875dbdb37da7171141d33a56671962c2b528d4ec3e01a76d042e
  vecnormalize.npz: c3ed33acdd382b7fedb6ed41362274a9ad0bdb9a3d176af37427b86c2fddc9ff
