# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-pos --task track --seed 0 --out smc_gym/pretrained/ppo-pos/track/seed0
  --no-progress --no-plot
command_wall_seconds: 523.9
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 3.85
- 5.32
- 4.43
finished: '2026-12-22 06:39:02'
