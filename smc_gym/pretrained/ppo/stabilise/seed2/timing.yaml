# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo --task stabilise --seed 2 --out smc_gym/pretrained/ppo/stabilise/seed2
  --no-progress --no-plot
command_wall_seconds: 541.6
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 6.79
- 9.34
- 8.5
finished: '2026-12-14 18:41:46'
