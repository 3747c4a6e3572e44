# @package _global_
# A non-cubic grid with odd, unequal cell counts (multigrid coarsens each axis on its own).
defaults:
  - override /pressure: mgpcg
case:
  name: non_cubic
  description: "non-cubic grid [40,18,27], pressure=mgpcg"
  expect: bounded
grid:
  shape: [40, 18, 27]
run:
  steps: 600                 # the default run's length
