# @package _global_
# The inviscid Taylor-Green vortex (conf/scene/validation_taylor_green.yaml) on 64 x 1 x 64 cells
# (one mode across the box: 128 cells per wavelength), 100 steps of 0.1 (t = 10, CFL 0.1).
# Check (steamlab/studies/validation.py CASES["taylor_green"]): the kinetic energy kept, against
# exp(-2 nu k^2 t) = 1 for nu = 0.
# Alone: steamlab +validation=taylor_green
defaults:
  - override /scene: validation_taylor_green
case:
  name: taylor_green
  description: "an inviscid Taylor-Green vortex keeps its kinetic energy"
grid:
  shape: [64, 1, 64]
run:
  steps: 100
  dt: 0.1
output:
  fields_every: 0
