# A short, noisy, disturbed, mismatched ASMC run for tests/test_golden_runs.py.
base: ../../configs/thesis.yaml
title: "golden: short ASMC run"
simulation:
  duration_s: 0.4
  disturbance_amplitude_N_m: 0.2
  disturbance_period_s: 0.25
  encoder_resolution_deg: 0.01
  encoder_noise_deg: 0.005
  speed_noise_deg_s: 0.05
  plant:
    platform_mass_scale: 1.5
    payload_mass_kg: 0.3
