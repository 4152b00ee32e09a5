# Case 3: ASMC with the default controller parameters, against case3-smc.
base: ../thesis.yaml
title: "Case 3: ASMC"
control:
  controller: asmc
