# @package _global_
# The strong buoyancy of Table 3.1's T_a = 0.1 with the Fig 3.4 scene (no surface noise, the
# printed drag exponent beta = 0.07), for 1000 steps.
defaults:
  - override /scene: fig3_4
case:
  name: strong_buoyancy_fig3_4
  description: "T_a=0.1 (Fig 3.4), 1000 steps"
  expect: bounded
run:
  steps: 1000
