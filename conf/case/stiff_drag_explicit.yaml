# @package _global_
# The same stiff drag with forward Euler, unstable for C_D dt > 2: refused when the run is
# built, naming drag.max_kdt.
defaults:
  - override /drag: explicit
case:
  name: stiff_drag_explicit
  description: "stiff drag C_D dt=10, drag=explicit"
  expect: refused
scene:
  C_D: 100.0
  beta: 1.0
run:
  steps: 600                 # the default run's length
