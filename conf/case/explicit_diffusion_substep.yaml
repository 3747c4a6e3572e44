# @package _global_
# Explicit diffusion far past its limit: D_t dt / h^2 = 3, 18 times the forward-Euler bound 1/6.
# diffusion=explicit sub-steps (20 sub-steps here) and keeps the maximum principle.
defaults:
  - override /diffusion: explicit
case:
  name: explicit_diffusion_substep
  description: "explicit diffusion at 18x its limit (scene.D_t=30), sub-stepped"
  expect: bounded
scene:
  D_t: 30.0
run:
  steps: 600                 # the default run's length
