# Case 4: the MOPSO pick (thesis Chapter 5.1) as the desired path; switching gain reduced
# 10 times (thesis: "we reduce the switching gain of the SMC by 10 times").
# The path is `hexjax plan --out runs/plan` output; or pass --reference CSV.
base: ../thesis.yaml
title: "Case 4: MOPSO path, disturbance-free"
control:
  switching_gain_N_m: 0.1
simulation:
  reference: runs/plan/trajectory.csv
