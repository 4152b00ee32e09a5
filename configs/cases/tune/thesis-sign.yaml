# Tuning, training: the thesis path read by 12-bit encoders with noise, deployed with the
# thesis's sign switching (trained with the thin tanh of hexjax.tune.SIGN_LAYER_SCALE).
base: ../../thesis.yaml
title: "train: thesis path, 12-bit encoders, noise, sign switching"
control:
  switching: sign
simulation:
  encoder_resolution_deg: 0.088
  encoder_noise_deg: 0.01
  speed_noise_deg_s: 0.5
