# Tuning, held out: another multi-sine, the plate 2x heavier with a heavier payload.
base: ../../thesis.yaml
title: "held out: multi-sine 1, plate 2x, payload 0.8 kg"
simulation:
  reference: multisine
  multisine_seed: 1
  plant:
    platform_mass_scale: 2.0
    payload_mass_kg: 0.8
