# Wall time of the training command, measured by train/ship.py.
command: python train/train.py --algo ppo-pos --task stabilise --seed 0 --out smc_gym/pretrained/ppo-pos/stabilise/seed0
  --no-progress --no-plot
command_wall_seconds: 444.3
runs_side_by_side: 2
torch_threads: 1
load_average_1_5_15_min:
- 4.64
- 5.87
- 4.51
finished: '2026-12-22 06:37:42'
