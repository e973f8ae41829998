# python train/check_horizon.py on held-out seeds (nominal env).
env_id: SmcCartPole-square-v0
seeds: 1000..1049
episodes: 50
reached_horizon: 48
fraction: 0.96
required_fraction: 0.95
passed: true
mean_return: 5311.727381993676
failures:
  fallen: 2
