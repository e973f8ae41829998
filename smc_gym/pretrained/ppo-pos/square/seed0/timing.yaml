# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-pos --task square --seed 0 --out smc_gym/pretrained/ppo-pos/square/seed0
  --no-progress --no-plot
command_wall_seconds: 612.3
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 4.02
- 5.03
- 4.83
finished: '2026-12-22 06:48:04'
