# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-pos --task stabilise --seed 1 --out smc_gym/pretrained/ppo-pos/stabilise/seed1
  --no-progress --no-plot
command_wall_seconds: 390.2
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 4.74
- 5.76
- 5.01
finished: '2026-12-22 06:46:04'
