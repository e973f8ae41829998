# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-rarl --task stabilise --seed 0 --out smc_gym/pretrained/ppo-rarl/stabilise/seed0
  --no-progress --no-plot
command_wall_seconds: 479.1
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 5.73
- 4.34
- 2.55
finished: '2026-12-22 09:11:36'
