# @package _global_
# The strong buoyancy of Table 3.1's T_a = 0.1 (Fig 3.3: 19 times the buoyancy of T_a = 1),
# inviscid, for 1000 steps.
defaults:
  - override /scene: fig3_3
case:
  name: strong_buoyancy_fig3_3
  description: "T_a=0.1 (Fig 3.3), 1000 steps"
  expect: bounded
run:
  steps: 1000
