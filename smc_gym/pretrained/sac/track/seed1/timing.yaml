# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo sac --task track --seed 1 --out smc_gym/pretrained/sac/track/seed1
  --no-progress --no-plot
command_wall_seconds: 263.0
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 4.17
- 6.52
- 6.97
finished: '2026-12-14 18:13:01'
