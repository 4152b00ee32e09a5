# Case 4 under the disturbance torque.
base: ../thesis.yaml
title: "Case 4: MOPSO path, disturbance"
control:
  switching_gain_N_m: 0.1
simulation:
  reference: runs/plan/trajectory.csv
  disturbance_amplitude_N_m: 0.2
