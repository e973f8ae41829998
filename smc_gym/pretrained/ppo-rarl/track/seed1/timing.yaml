# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-rarl --task track --seed 1 --out smc_gym/pretrained/ppo-rarl/track/seed1
  --no-progress --no-plot
command_wall_seconds: 1171.5
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 7.24
- 8.65
- 8.03
finished: '2026-12-22 09:58:15'
