# Case 2: plate mass 5 Mp in the plant; the controller keeps the nominal model (Mp).
#
# On this (large, workspace-fitted) hexapod the 5 Mp plate needs 6.1 N·m to hold at home and
# 14.2 N·m at the peak of the test path, beyond the MX-106's 8.4 N·m, and the nominal model's
# torque error reaches ~11 N·m. The thesis's simulations model no saturation, so this case
# lifts the servo limit and, by the SMC design rule K > |Δτ|, sets the switching gain above
# that error, with a wider boundary layer: it tests robustness to the mass, not the servo's
# size (as tests/test_simulate.py does). With the MX-106 limit the run saturates and is
# reported diverged at 0.89 s; with the limit lifted but the thesis's K = 1, at 1.98 s.
base: ../thesis.yaml
title: "Case 2: 5 Mp in the plant"
servo:
  torque_limit_N_m: 1000
control:
  switching_gain_N_m: 12
  boundary_layer_rad_s: 1.0
simulation:
  disturbance_amplitude_N_m: 0.2
  plant:
    platform_mass_scale: 5
