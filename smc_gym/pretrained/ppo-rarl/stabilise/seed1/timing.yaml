# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-rarl --task stabilise --seed 1 --out smc_gym/pretrained/ppo-rarl/stabilise/seed1
  --no-progress --no-plot
command_wall_seconds: 777.2
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 10.38
- 8.91
- 6.59
finished: '2026-12-22 09:45:45'
