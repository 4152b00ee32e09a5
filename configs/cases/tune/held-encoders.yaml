# Tuning, held out: another multi-sine, 13-bit encoders with more noise.
base: ../../thesis.yaml
title: "held out: multi-sine 1, 13-bit encoders, noise"
simulation:
  reference: multisine
  multisine_seed: 1
  encoder_resolution_deg: 0.044
  encoder_noise_deg: 0.02
  speed_noise_deg_s: 1.0
