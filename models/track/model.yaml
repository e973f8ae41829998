# Which model of the run model.zip is (config key `keep`).
selected: last
num_timesteps: 1007616
