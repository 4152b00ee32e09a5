base: ../../thesis.yaml
title: "identify: a 20 s recording of another plant the fit is not told, a slower servo"
simulation:
  duration_s: 20
  reference: multisine
  multisine_seed: 3
  encoder_resolution_deg: 0.0439453125
  encoder_noise_deg: 0.005
  plant:
    platform_mass_scale: 1.15
    payload_mass_kg: 0.5
    viscous_friction_N_m_s_rad: 0.03
    coulomb_friction_N_m: 0.12
    torque_lag_s: 0.008
    torque_bias_N_m: -0.04
    encoder_offset_deg: [-0.15, 0.1, 0.2, -0.05, 0.12, -0.2]
