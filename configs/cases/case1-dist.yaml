# Case 1 with the disturbance torque added to the controller's output (thesis Eq. 4-39).
# The thesis's amplitude is lost from the extract; ours is a config value.
base: ../thesis.yaml
title: "Case 1: ASMC, disturbance"
simulation:
  disturbance_amplitude_N_m: 0.2
  disturbance_period_s: 1
