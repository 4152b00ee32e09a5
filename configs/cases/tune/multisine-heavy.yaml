# Tuning, training: a six-axis multi-sine, the plate 1.5x heavier with a payload.
base: ../../thesis.yaml
title: "train: multi-sine 0, plate 1.5x, payload 0.5 kg"
simulation:
  reference: multisine
  multisine_seed: 0
  plant:
    platform_mass_scale: 1.5
    payload_mass_kg: 0.5
