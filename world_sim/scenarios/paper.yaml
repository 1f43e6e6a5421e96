# The paper's own settings (Jha et al. 2016, §5): `swarmnav run --scenario paper`.
# The defaults are the best configuration known; where they differ from the paper, this file pins the
# paper's value, so that a figure or table that reproduces the paper's surface runs exactly its settings.
# The paper's numbers (N = 150, 500 x 500, R_s = 50, theta = 0.02, imq, sigma = 50, ...) are also the
# defaults and are written out here so that the scenario says them whatever the defaults become.
n_sensors: 150
area_width: 500.0
area_height: 500.0
sensor_range: 50.0
theta: 0.02
gossip: biased
weighting: beta
kernel: imq
rbf_sigma: 50.0
rbf_smoothing: 0      # the paper's surface interpolates the heard beliefs (the default is auto)
