# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-pos --task track --seed 1 --out smc_gym/pretrained/ppo-pos/track/seed1
  --no-progress --no-plot
command_wall_seconds: 495.8
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 4.69
- 4.96
- 4.9
finished: '2026-12-22 06:54:36'
