# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-dr --task stabilise --seed 1 --out smc_gym/pretrained/ppo-dr/stabilise/seed1
  --no-progress --no-plot
command_wall_seconds: 420.0
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 6.49
- 5.73
- 6.72
finished: '2026-12-14 19:12:08'
