# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-dr --task stabilise --seed 0 --out smc_gym/pretrained/ppo-dr/stabilise/seed0
  --no-progress --no-plot
command_wall_seconds: 538.2
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 7.32
- 7.67
- 8.21
finished: '2026-12-14 18:57:14'
