# @package _global_
# The viscous Taylor-Green vortex between free-slip walls (conf/scene/validation_taylor_green_viscous.yaml)
# on 32 x 2 x 32 cells (64 per wavelength), 200 steps of 0.1 (t = 20: the energy falls to 0.68).
# Check (steamlab/studies/validation.py CASES["taylor_green_viscous"]): E(t) / E(t_1) against
# exp(-2 nu (k_x^2 + k_z^2) (t - t_1)).
# Alone: steamlab +validation=taylor_green_viscous
defaults:
  - override /scene: validation_taylor_green_viscous
case:
  name: taylor_green_viscous
  description: "a viscous Taylor-Green vortex decays at exp(-2 nu k^2 t) between free-slip walls"
grid:
  shape: [32, 2, 32]
run:
  steps: 200
  dt: 0.1
output:
  fields_every: 0
