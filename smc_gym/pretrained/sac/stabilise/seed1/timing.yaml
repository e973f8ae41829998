# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo sac --task stabilise --seed 1 --out smc_gym/pretrained/sac/stabilise/seed1
  --no-progress --no-plot
command_wall_seconds: 420.6
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 8.81
- 9.1
- 7.72
finished: '2026-12-14 18:09:19'
