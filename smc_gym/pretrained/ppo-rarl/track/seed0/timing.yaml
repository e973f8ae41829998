# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-rarl --task track --seed 0 --out smc_gym/pretrained/ppo-rarl/track/seed0
  --no-progress --no-plot
command_wall_seconds: 648.9
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 8.42
- 6.59
- 3.61
finished: '2026-12-22 09:32:09'
