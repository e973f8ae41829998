# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-dr --task square --seed 1 --out smc_gym/pretrained/ppo-dr/square/seed1
  --no-progress --no-plot
command_wall_seconds: 542.9
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 5.95
- 5.97
- 6.42
finished: '2026-12-14 19:21:25'
