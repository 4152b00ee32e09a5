# Tuning, held out: another multi-sine, a disturbance of another period.
base: ../../thesis.yaml
title: "held out: multi-sine 1, disturbance 0.4 N·m at 0.4 s"
simulation:
  reference: multisine
  multisine_seed: 1
  disturbance_amplitude_N_m: 0.4
  disturbance_period_s: 0.4
