# Case 2: plate mass 5 Mp in the plant; the controller keeps the nominal model (Mp).
base: ../thesis.yaml
title: "Case 2: 5 Mp in the plant"
simulation:
  disturbance_amplitude_N_m: 0.2
  plant:
    platform_mass_scale: 5
