# Tuning, training: a six-axis multi-sine, the plate 2.5x heavier with a payload (heavier than
# any held-out case, so that those lie between it and the nominal plate).
base: ../../thesis.yaml
title: "train: multi-sine 0, plate 2.5x, payload 1.2 kg"
simulation:
  reference: multisine
  multisine_seed: 0
  plant:
    platform_mass_scale: 2.5
    payload_mass_kg: 1.2
