base: ../../thesis.yaml
title: "identify: 20 s of train.yaml's plant on a faster, wider multi-sine (viscous friction)"
simulation:
  duration_s: 20
  reference: multisine
  multisine_seed: 3
  # the train recording's path, twice as wide and four times as fast: cranks at 0.5 rad/s RMS
  # (1.6 peak) for 0.06, the torque 7.2 N·m at most (of 8.4)
  reference_scale: 2
  multisine_band_Hz: [0.4, 2.0]
  encoder_resolution_deg: 0.0439453125
  encoder_noise_deg: 0.005
  plant:
    platform_mass_scale: 1.3
    payload_mass_kg: 0.3
    viscous_friction_N_m_s_rad: 0.05
    coulomb_friction_N_m: 0.08
    torque_lag_s: 0.004
    torque_bias_N_m: 0.05
    encoder_offset_deg: [0.1, -0.2, 0.15, 0.05, -0.1, 0.2]
