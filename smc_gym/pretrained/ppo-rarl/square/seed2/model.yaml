# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-rarl
sb3_class: PPO
task: square
env_id: SmcCartPole-square-v0
seed: 2
normalized: true
selected: best
num_timesteps: 475000
mean_eval_return: 5501.4990234375
reason: 'keep: best; the best mean evaluation return of the run''s 19 evaluations
  (trained to 491520 steps)'
adversary:
  bound: 0.4
  trained_timesteps: 196608
  folder: adversary
trained_timesteps: 491520
wall_seconds: 1002.0
segments:
- from_steps: 0
  to_steps: 491520
  wall_seconds: 1002.0
sha256:
  model.zip: 7ed848b0c5ce534963085c865507e160c491c3b3153530687adb94a8db0af6a0
  vecnormalize.npz: 72b3b5cdb07499e1a1e90ae3bac9bd21719b92f16fc61518bc8ed1cfe291f051
