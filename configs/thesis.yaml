# hexjax default config: the hexapod of the 2021 thesis, as far as it can be rebuilt.
#
# The thesis's table of dimensions is lost from its text; its workspace (Chapter 3.1) and
# plate mass are not. The geometry and the pose limits below were found by
# `scripts/fit_geometry.py` (an evolution strategy over 12 parameters: radii, pair angles,
# crank and rod lengths, crank-plane angle, home height, servo angle limit, the two joint
# cone limits and the type II threshold) so that the single-axis workspace scan
# (`hexjax workspace`) reproduces the thesis's bounds, x, y ±200 mm, z −50…+140 mm,
# roll/pitch/yaw ±15°, each within 10%. Refine a changed design with
#     python scripts/fit_geometry.py --config configs/thesis.yaml --refine
# Every physical value carries its unit in its key (_mm or _m, _deg or _rad, ...).

geometry:
  base_radius_mm: 540.810            # r_b, circle of servo shaft centres
  platform_radius_mm: 421.259        # r_p, circle of platform joint centres
  base_pair_angle_deg: 42.293        # μ, between the two shafts of a pair
  platform_pair_angle_deg: 49.396    # ζ, between the two platform joints of a pair
  crank_length_mm: 364.705           # a, shaft axis to crank-tip joint centre
  rod_length_mm: 910.941             # s, joint centre to joint centre
  crank_plane_angle_deg: -49.981     # crank plane direction from the radial direction
  home_height_mm: 698.834            # h0; null would level the cranks at home
  branch: 1                          # IK assembly branch (+1: asin, −1: π − asin)

inertia:
  platform_mass_kg: 2.2639           # thesis, Chapter 5.2
  # Uniform disc of radius 450 mm: m r²/4, m r²/4, m r²/2.
  platform_inertia_kg_m2: [0.1146, 0.1146, 0.2292]
  platform_com_mm: [0.0, 0.0, 0.0]
  crank_mass_kg: 0.18                # aluminium arm with hub
  crank_com_mm: 150.0                # from the shaft, along the arm
  crank_inertia_kg_m2: 0.0072        # arm about the shaft (≈ m a²/3)
  rotor_inertia_kg_m2: 0.0           # servo rotor reflected to the output; 0: not modelled
  rod_mass_kg: 0.10                  # carbon tube with two rod ends
  gravity_m_s2: 9.81

friction:
  viscous_N_m_s_rad: 0.0
  coulomb_N_m: 0.0
  coulomb_speed_rad_s: 0.01

servo:
  # ROBOTIS Dynamixel MX-106 at 12 V (datasheet): stall torque 8.4 N·m, no-load speed
  # 45 rpm = 4.712 rad/s; its profile acceleration tops out at 254 × 8.583 deg/s².
  # It turns a full circle; the crank's travel is limited by mechanical stops at ±angle_limit.
  model: Dynamixel MX-106 (12 V)
  angle_limit_deg: 74.698
  speed_limit_rad_s: 4.712
  acceleration_limit_deg_s2: 2180.0
  torque_limit_N_m: 8.4

joints:
  # Each ball joint's housing is aligned with its rod at home; these are the largest
  # deflections from that axis (fitted; rod ends and ball joints typically allow 15–30°).
  crank_cone_limit_deg: 23.028
  platform_cone_limit_deg: 15.437

singularity:
  characteristic_length_mm: null     # null: the platform radius
  type2_threshold: 0.2434            # least allowed σ_min/σ_max of the Plücker matrix (fitted)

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
  # Bounds of each knot interval. The lower one lets the servo's limits set the fastest motion:
  # at 0.05 s every interval of the fastest member sat on it (6 x 0.05 = 0.3 s) over a grid of
  # targets; at 0.01 s its torque margin reaches ~0 first (docs/BENCHMARKS.md), and a span
  # still holds 10 samples of the 1 kHz re-check.
  interval_s: [0.01, 1.0]
  increment: [0.01, 1.0]  # bounds of each summation increment
  n_particles: 200
  n_repository: 100
  n_iterations: 200
  n_samples: 1000  # per candidate trajectory at full fidelity
  fidelity: low  # the swarm by quadrature, 4 Gauss-Legendre nodes a knot span; the front exact
  quadrature_nodes: 4
  search_dtype: float64  # the swarm's float type (float32: faster; the front is checked in float64)
  polish: true  # each front member descends its Chebyshev scalarisation by gradient
  polish_steps: 40
  polish_learning_rate: 0.03
  polish_hypervolume_steps: 0  # then every member together climbs the front's hypervolume (40: +~24 s cold, +~1.5 s warm)
  polish_hypervolume_learning_rate: 0.003
  polish_gap_fill: true  # last, as many rays the front leaves uncovered as the repository has room for
  check_step_s: 0.001  # the pick is re-checked at 1 kHz
  weights: [1, 1, 1]  # pick: time, path length, mean torque
  checkpoint_every: 10
control:  # adaptive sliding-mode control (SPEC §7); α, K_p(0), K_d(0), ω, ξ from thesis Table 5-4
  controller: asmc
  switching: tanh
  boundary_layer_rad_s: 0.05
  surface_slope_rad_s: 50
  switching_gain_N_m: 1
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
    mjx_impl: jax  # the mjx plant's MJX: its JAX pipeline, or warp (MuJoCo Warp: a GPU's, float32)
    mjx_integrator: implicitfast  # or RK4 (no half-step lead, 4× the work) or Euler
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
