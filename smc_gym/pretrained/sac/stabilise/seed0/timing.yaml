# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo sac --task stabilise --seed 0 --out smc_gym/pretrained/sac/stabilise/seed0
  --no-progress --no-plot
command_wall_seconds: 385.1
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 7.74
- 7.83
- 6.03
finished: '2026-12-14 17:59:11'
