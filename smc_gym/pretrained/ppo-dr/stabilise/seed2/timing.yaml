# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-dr --task stabilise --seed 2 --out smc_gym/pretrained/ppo-dr/stabilise/seed2
  --no-progress --no-plot
command_wall_seconds: 437.3
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 7.35
- 6.54
- 6.51
finished: '2026-12-14 19:26:13'
