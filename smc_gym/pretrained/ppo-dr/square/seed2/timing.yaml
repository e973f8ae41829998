# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-dr --task square --seed 2 --out smc_gym/pretrained/ppo-dr/square/seed2
  --no-progress --no-plot
command_wall_seconds: 479.1
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 9.74
- 7.91
- 7.01
finished: '2026-12-14 19:34:30'
