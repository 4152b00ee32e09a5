# Tuning, held out: all mismatches, deployed with the thesis's sign switching.
base: ../../thesis.yaml
title: "held out: all mismatches, sign switching"
control:
  switching: sign
simulation:
  reference: multisine
  multisine_seed: 1
  disturbance_amplitude_N_m: 0.4
  disturbance_period_s: 0.4
  encoder_resolution_deg: 0.044
  encoder_noise_deg: 0.02
  speed_noise_deg_s: 1.0
  plant:
    platform_mass_scale: 2.0
    payload_mass_kg: 0.8
