# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo --task stabilise --seed 1 --out smc_gym/pretrained/ppo/stabilise/seed1
  --no-progress --no-plot
command_wall_seconds: 264.5
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 3.92
- 4.86
- 6.02
finished: '2026-12-14 18:24:51'
