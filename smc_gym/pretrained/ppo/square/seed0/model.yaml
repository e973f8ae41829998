# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
# Trained with `python train/ppo.py --task square --seed 0` (command.txt) before train/train.py existed; the wall time is the whole command's, measured then on this machine.
algo: ppo
sb3_class: PPO
task: square
env_id: SmcCartPole-square-v0
seed: 0
normalized: true
selected: best
num_timesteps: 350000
reason: 'keep: best; the best mean evaluation return of the run''s evaluations (trained
  to 602112 steps)'
mean_eval_return: 5695.66064453125
trained_timesteps: 602112
wall_seconds: 277.0
segments:
- from_steps: 0
  to_steps: 602112
  wall_seconds: 277.0
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 3b22174c33b75b56f49be580fc4b1b7e4e273ab7ef6209f364749fbc0c381b77
  vecnormalize.npz: a0d59cc361d8639b8e8bed6f1b1aed09a31ab6af0aee5d619e61396f370dc93b
