# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-rarl --task stabilise --seed 2 --out smc_gym/pretrained/ppo-rarl/stabilise/seed2
  --no-progress --no-plot
command_wall_seconds: 511.1
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 7.51
- 6.6
- 7.1
finished: '2026-12-22 10:07:14'
