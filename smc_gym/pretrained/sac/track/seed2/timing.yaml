# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo sac --task track --seed 2 --out smc_gym/pretrained/sac/track/seed2
  --no-progress --no-plot
command_wall_seconds: 371.9
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 5.49
- 6.51
- 6.84
finished: '2026-12-14 18:19:35'
