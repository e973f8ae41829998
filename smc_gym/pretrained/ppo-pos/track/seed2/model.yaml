# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-pos
sb3_class: PPO
task: track
env_id: SmcCartPole-track-v0
seed: 2
normalized: true
observe: positions
frame_stack: 8
selected: best
num_timesteps: 600000
mean_eval_return: 2956.650634765625
reason: 'keep: best; the best mean evaluation return of the run''s 14 evaluations
  (trained to 704512 steps)'
trained_timesteps: 704512
wall_seconds: 244.9
segments:
- from_steps: 0
  to_steps: 704512
  wall_seconds: 244.9
sha256:
  model.zip: a91915c5044cc9bcd5808d38e36b1e74bace9eff70043b85db8f245da106724d
  vecnormalize.npz: 4a3652bc8e86ce78f006207590e8f8edafc863e79e6c212f16f295b69fb0f857
