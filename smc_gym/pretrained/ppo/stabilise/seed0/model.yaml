# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
# Trained with `python train/ppo.py --task stabilise --seed 0` (command.txt) before train/train.py existed; the wall time is the whole command's, measured then on this machine.
algo: ppo
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 0
normalized: true
selected: best
num_timesteps: 760000
reason: 'keep: best; the best mean evaluation return of the run''s evaluations (trained
  to 802816 steps)'
mean_eval_return: 1967.662841796875
trained_timesteps: 802816
wall_seconds: 168.0
segments:
- from_steps: 0
  to_steps: 802816
  wall_seconds: 168.0
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: ad31c4f97ca1506f3163fed6cdec745dd78b88aae8ef9b40ddd00abcc8f20063
  vecnormalize.npz: 17ad8516569a4d149e4e3c9a5f7a69a6e9ad037c217a31f9786b462f24bb75ab
