# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo sac --task track --seed 0 --out smc_gym/pretrained/sac/track/seed0
  --no-progress --no-plot
command_wall_seconds: 543.9
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 9.27
- 8.53
- 6.59
finished: '2026-12-14 18:01:49'
