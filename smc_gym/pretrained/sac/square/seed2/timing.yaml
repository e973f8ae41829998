# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo sac --task square --seed 2 --out smc_gym/pretrained/sac/square/seed2
  --no-progress --no-plot
command_wall_seconds: 276.8
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 4.11
- 5.46
- 6.37
finished: '2026-12-14 18:22:43'
