# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 1
normalized: true
selected: best
num_timesteps: 780000
mean_eval_return: 1957.13671875
reason: 'keep: best; the best mean evaluation return of the run''s 40 evaluations
  (trained to 802816 steps)'
trained_timesteps: 802816
wall_seconds: 257.0
segments:
- from_steps: 0
  to_steps: 802816
  wall_seconds: 257.0
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: e26d27cd606d466d8a2ef092ac5677c7be8aa11062a61e63d54669c957ce4709
  vecnormalize.npz: 85e076c509f4acb561640b904880af85e134e4d17035d1f9155d7a01d8f9683e
