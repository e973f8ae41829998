# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo sac --task stabilise --seed 2 --out smc_gym/pretrained/sac/stabilise/seed2
  --no-progress --no-plot
command_wall_seconds: 267.8
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 7.06
- 6.84
- 6.96
finished: '2026-12-14 18:17:47'
