# Case 2: plate mass Mp in the plant (the nominal model's), under the disturbance.
base: ../thesis.yaml
title: "Case 2: Mp = 2.2639 kg"
simulation:
  disturbance_amplitude_N_m: 0.2
