# Which model of the run model.zip is (config key `keep`).
selected: best
mean_eval_return: 5695.66064453125
num_timesteps: 350000
