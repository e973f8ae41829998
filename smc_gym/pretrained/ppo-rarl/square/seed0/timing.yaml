# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-rarl --task square --seed 0 --out smc_gym/pretrained/ppo-rarl/square/seed0
  --no-progress --no-plot
command_wall_seconds: 980.3
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 7.93
- 7.46
- 4.93
finished: '2026-12-22 09:37:49'
