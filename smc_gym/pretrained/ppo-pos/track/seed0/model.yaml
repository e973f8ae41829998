# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-pos
sb3_class: PPO
task: track
env_id: SmcCartPole-track-v0
seed: 0
normalized: true
observe: positions
frame_stack: 8
selected: best
num_timesteps: 650000
mean_eval_return: 2950.672119140625
reason: 'keep: best; the best mean evaluation return of the run''s 14 evaluations
  (trained to 704512 steps)'
trained_timesteps: 704512
wall_seconds: 509.9
segments:
- from_steps: 0
  to_steps: 704512
  wall_seconds: 509.9
sha256:
  model.zip: 4d1d692b88891ea9df657fed5cc2d2dbf6ab0af6b5e8dff9e1062e908fc995da
  vecnormalize.npz: 45d840a4099894b68cdb4905cf39cdd0bbe2ee433d98e6e55887995a5e157381
