# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-dr --task track --seed 0 --out smc_gym/pretrained/ppo-dr/track/seed0
  --no-progress --no-plot
command_wall_seconds: 701.5
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 4.6
- 6.35
- 7.56
finished: '2026-12-14 19:04:49'
