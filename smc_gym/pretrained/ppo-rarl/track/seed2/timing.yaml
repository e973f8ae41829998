# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-rarl --task track --seed 2 --out smc_gym/pretrained/ppo-rarl/track/seed2
  --no-progress --no-plot
command_wall_seconds: 885.3
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 9.0
- 10.04
- 9.19
finished: '2026-12-22 10:22:27'
