# @package _global_
# The box of the Rayleigh-Benard scenes (conf/scene/rayleigh_benard_*.yaml): a layer of depth d = 1
# between plates, 16 cells across it (h = d / 16), one wavelength of 2.0 d along x (periodic), one
# cell in y (periodic: quasi-2-D), and the step of steamlab/studies/rayleigh_benard.py (dt = 0.05 h^2
# kappa^-1). t = 0.45 d^2 / kappa is 2304 steps: give run.steps=2304. The command line still wins.
grid:
  shape: [32, 1, 16]
  h: 0.0625
  sides: periodic
  top: wall
run:
  dt: 1.953125e-4
