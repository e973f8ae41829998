# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-dr --task square --seed 0 --out smc_gym/pretrained/ppo-dr/square/seed0
  --no-progress --no-plot
command_wall_seconds: 626.3
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 4.86
- 5.77
- 7.09
finished: '2026-12-14 19:08:09'
