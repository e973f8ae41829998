# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-pos --task square --seed 2 --out smc_gym/pretrained/ppo-pos/square/seed2
  --no-progress --no-plot
command_wall_seconds: 311.8
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 2.86
- 4.04
- 4.54
finished: '2026-12-22 07:06:04'
