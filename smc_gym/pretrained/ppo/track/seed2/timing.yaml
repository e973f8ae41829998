# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo --task track --seed 2 --out smc_gym/pretrained/ppo/track/seed2
  --no-progress --no-plot
command_wall_seconds: 656.7
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 5.76
- 8.51
- 8.6
finished: '2026-12-14 18:47:58'
