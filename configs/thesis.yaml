# PROVISIONAL geometry: being fitted by scripts/fit_geometry.py; values will change.
geometry:
  base_radius_mm: 200
  platform_radius_mm: 150
  base_pair_angle_deg: 20
  platform_pair_angle_deg: 80
  crank_length_mm: 100
  rod_length_mm: 300
  crank_plane_angle_deg: 90
inertia:
  platform_mass_kg: 2.2639
  platform_inertia_kg_m2: [0.015, 0.015, 0.03]
  crank_mass_kg: 0.05
  crank_com_mm: 40
  crank_inertia_kg_m2: 1.0e-4
  rod_mass_kg: 0.03
servo:
  model: test
  angle_limit_deg: 80
  speed_limit_rad_s: 5
  acceleration_limit_rad_s2: 40
  torque_limit_N_m: 8
singularity:
  type2_threshold: 0.02
joints:
  crank_cone_limit_deg: 40
  platform_cone_limit_deg: 40
workspace:
  x_mm: [-200, 200]
  y_mm: [-200, 200]
  z_mm: [-50, 140]
  roll_deg: [-15, 15]
  pitch_deg: [-15, 15]
  yaw_deg: [-15, 15]
planner:
  # Thesis Chapter 5.1: from home to [-50, 50, -20 mm, -4, -6, -5 deg].
  target: {x_mm: -50, y_mm: 50, z_mm: -20, roll_deg: -4, pitch_deg: -6, yaw_deg: -5}
  interval_s: [0.05, 1.0]  # bounds of each knot interval
  increment: [0.01, 1.0]  # bounds of each summation increment
  n_particles: 200
  n_repository: 100
  n_iterations: 200
  n_samples: 1000  # per candidate trajectory
  check_step_s: 0.001  # the pick is re-checked at 1 kHz
  weights: [1, 1, 1]  # pick: time, path length, mean torque
  checkpoint_every: 10
control:  # adaptive sliding-mode control (SPEC §7); α, K_p(0), K_d(0), ω, ξ from thesis Table 5-4
  controller: asmc
  switching: tanh
  boundary_layer_rad_s: 0.05
  surface_slope_rad_s: 50
  switching_gain_N_m: 0.1
  kp_rate: 0.1
  kd_rate: 0.01
  kp_initial_N_m_rad: 5
  kd_initial_N_m_s_rad: 0.005
  natural_frequency_rad_s: 5
  damping_ratio: 2
  lyapunov_weight: 1
simulation:  # closed loop: RK4 at 1 ms for 10 s (thesis: Simulink ode4)
  duration_s: 10
  time_step_s: 0.001
  plant:
    kind: analytic
    platform_mass_scale: 1
    payload_mass_kg: 0
  reference: thesis
  reference_scale: 1
  disturbance_amplitude_N_m: 0
  disturbance_period_s: 1
  encoder_resolution_deg: 0
  encoder_noise_deg: 0
  speed_noise_deg_s: 0
  divergence_error_deg: 30
