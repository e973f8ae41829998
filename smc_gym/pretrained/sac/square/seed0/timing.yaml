# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo sac --task square --seed 0 --out smc_gym/pretrained/sac/square/seed0
  --no-progress --no-plot
command_wall_seconds: 510.5
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 9.01
- 9.15
- 7.61
finished: '2026-12-14 18:08:00'
