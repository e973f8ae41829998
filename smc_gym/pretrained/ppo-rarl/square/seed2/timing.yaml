# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-rarl --task square --seed 2 --out smc_gym/pretrained/ppo-rarl/square/seed2
  --no-progress --no-plot
command_wall_seconds: 1011.3
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 5.85
- 8.79
- 8.88
finished: '2026-12-22 10:24:56'
