# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-pos --task track --seed 2 --out smc_gym/pretrained/ppo-pos/track/seed2
  --no-progress --no-plot
command_wall_seconds: 249.4
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 3.51
- 4.45
- 4.71
finished: '2026-12-22 07:04:52'
