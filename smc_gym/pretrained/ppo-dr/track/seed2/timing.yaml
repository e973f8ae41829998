# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-dr --task track --seed 2 --out smc_gym/pretrained/ppo-dr/track/seed2
  --no-progress --no-plot
command_wall_seconds: 645.6
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 8.85
- 7.01
- 6.64
finished: '2026-12-14 19:32:35'
