# Thesis Chapter 5.2, case 1: ASMC on the test path, no disturbance.
base: ../thesis.yaml
title: "Case 1: ASMC, disturbance-free"
