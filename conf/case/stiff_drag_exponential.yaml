# @package _global_
# Stiff drag: C_D dt = 10 (C_D = 100, linear drag beta = 1).  drag=exponential integrates the
# relaxation exactly (u_p -> u + (u_p - u) exp(-C_D dt)), so it is stable for any C_D dt.
defaults:
  - override /drag: exponential
case:
  name: stiff_drag_exponential
  description: "stiff drag C_D dt=10, drag=exponential"
  expect: bounded
scene:
  C_D: 100.0
  beta: 1.0
run:
  steps: 600                 # the default run's length
