# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo --task square --seed 2 --out smc_gym/pretrained/ppo/square/seed2
  --no-progress --no-plot
command_wall_seconds: 630.7
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 8.41
- 8.73
- 8.63
finished: '2026-12-14 18:52:35'
