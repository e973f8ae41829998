# python train/check_horizon.py on held-out seeds (nominal env).
env_id: SmcCartPole-square-v0
seeds: 1000..1049
episodes: 50
reached_horizon: 50
fraction: 1.0
required_fraction: 0.95
passed: true
mean_return: 5501.212847542439
failures: {}
