# Case 2: plate mass 5 Mp in the plant; the controller keeps the nominal model (Mp).
#
# On this (large, workspace-fitted) hexapod the 5 Mp plate needs 6.1 N·m to hold at home and
# 14.2 N·m at the peak of the test path, beyond the MX-106's 8.4 N·m: the run saturates and is
# reported diverged (at 0.89 s). The thesis's simulations model no saturation; to test the
# controller's robustness to the mass alone, lift the limit and raise the switching gain above
# the model error (~11 N·m), as tests/test_simulate.py does:
#     servo: {torque_limit_N_m: 1000}
#     control: {switching_gain_N_m: 12, boundary_layer_rad_s: 1.0}
base: ../thesis.yaml
title: "Case 2: 5 Mp in the plant"
simulation:
  disturbance_amplitude_N_m: 0.2
  plant:
    platform_mass_scale: 5
