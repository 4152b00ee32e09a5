# Tuning, training: the multi-sine with servo friction and lag the controller does not know.
base: ../../thesis.yaml
title: "train: multi-sine 0, unmodelled friction, 5 ms lag"
simulation:
  reference: multisine
  multisine_seed: 0
  plant:
    viscous_friction_N_m_s_rad: 0.05
    coulomb_friction_N_m: 0.1
    torque_lag_ms: 5
