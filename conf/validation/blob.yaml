# @package _global_
# A supersaturated blob condensing in a closed box (conf/scene/validation_blob.yaml), 16^3 cells,
# 100 steps of 0.1. Checks (steamlab/studies/validation.py CASES["blob"]): the condensed mass at
# step 10 against the saturation adjustment of the fields at t = 0, the water budget and the
# liquid-water temperature over the run.
# Alone: steamlab +validation=blob
defaults:
  - override /scene: validation_blob
case:
  name: blob
  description: "a supersaturated blob condenses to its saturation-adjusted state in a closed box"
grid:
  shape: [16, 16, 16]
run:
  steps: 100
  dt: 0.1
output:
  fields_every: 0
