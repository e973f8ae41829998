# Which model of the run model.zip is (config key `keep`).
selected: best
mean_eval_return: 1967.662841796875
num_timesteps: 760000
