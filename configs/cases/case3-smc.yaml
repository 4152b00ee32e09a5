# Case 3: conventional SMC (thesis Eq. 4-7) with the sign switching function.
base: ../thesis.yaml
title: "Case 3: conventional SMC (sign)"
control:
  controller: smc
  switching: sign
