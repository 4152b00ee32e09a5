# Tuning (hexjax tune), training: the thesis test path, nominal plant.
base: ../../thesis.yaml
title: "train: thesis path, nominal"
