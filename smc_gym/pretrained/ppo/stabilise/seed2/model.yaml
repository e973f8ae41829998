# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 2
normalized: true
selected: best
num_timesteps: 700000
mean_eval_return: 1973.418701171875
reason: 'keep: best; the best mean evaluation return of the run''s 40 evaluations
  (trained to 802816 steps)'
trained_timesteps: 802816
wall_seconds: 533.4
segments:
- from_steps: 0
  to_steps: 802816
  wall_seconds: 533.4
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 375dafcb16776019a074ef067fc118e7504f8e5fb2caeaeff1622ebfc23adf60
  vecnormalize.npz: ea783f4cc42b4d14596c1cc2ff5bfb9738c8970de1586cb18716a8f0831f5bde
