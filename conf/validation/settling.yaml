# @package _global_
# Droplets settling in a held uniform wind (conf/scene/validation_settling.yaml): 300 steps of 0.1
# (30 time units, 33 e-foldings of the slip), 8 x 8 x 16 cells. A checkpoint at the last step holds
# the droplets' velocities. Checks (steamlab/studies/validation.py CASES["settling"]): the mean
# vertical and horizontal droplet velocity against the terminal velocity of the drag law.
# Alone: steamlab +validation=settling
defaults:
  - override /scene: validation_settling
case:
  name: settling
  description: "droplets at the drag law's terminal velocity in a uniform wind"
grid:
  shape: [8, 8, 16]
run:
  steps: 300
  dt: 0.1
output:
  fields_every: 0
  checkpoint_every: 300
