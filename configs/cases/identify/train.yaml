base: ../../thesis.yaml
title: "identify: a 20 s recording of a plant the fit is not told"
simulation:
  duration_s: 20
  reference: multisine
  multisine_seed: 3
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
