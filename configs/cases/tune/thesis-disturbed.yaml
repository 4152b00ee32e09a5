# Tuning, training: the thesis path under the disturbance torque.
base: ../../thesis.yaml
title: "train: thesis path, disturbance 0.3 N·m at 1 s"
simulation:
  disturbance_amplitude_N_m: 0.3
  disturbance_period_s: 1.0
