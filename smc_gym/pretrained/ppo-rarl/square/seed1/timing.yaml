# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-rarl --task square --seed 1 --out smc_gym/pretrained/ppo-rarl/square/seed1
  --no-progress --no-plot
command_wall_seconds: 1255.8
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 7.51
- 6.6
- 7.1
finished: '2026-12-22 10:07:14'
