# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo --task track --seed 1 --out smc_gym/pretrained/ppo/track/seed1
  --no-progress --no-plot
command_wall_seconds: 572.4
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 8.57
- 7.29
- 6.73
finished: '2026-12-14 18:32:22'
