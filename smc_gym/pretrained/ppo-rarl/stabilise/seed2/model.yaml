# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-rarl
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 2
normalized: true
selected: best
num_timesteps: 140000
mean_eval_return: 1965.9560546875
reason: 'keep: best; the best mean evaluation return of the run''s 24 evaluations
  (trained to 491520 steps)'
adversary:
  bound: 0.4
  trained_timesteps: 163840
  folder: adversary
trained_timesteps: 491520
wall_seconds: 500.3
segments:
- from_steps: 0
  to_steps: 491520
  wall_seconds: 500.3
sha256:
  model.zip: cdfd32c27ccb9c4a25872c1ba0eeaf6789d8d24c095f422606e5581f23bfd4da
  vecnormalize.npz: 31c31cb68beb2884f51b3469c93b0ee005d34f09e18aec82a552961f15b352ba
