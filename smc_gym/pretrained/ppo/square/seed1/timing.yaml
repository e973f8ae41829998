# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo --task square --seed 1 --out smc_gym/pretrained/ppo/square/seed1
  --no-progress --no-plot
command_wall_seconds: 681.3
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 13.64
- 10.34
- 8.07
finished: '2026-12-14 18:36:26'
