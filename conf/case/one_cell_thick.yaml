# @package _global_
# A domain one cell thick (ny = 1): a vertical 2-D slice of the scene.
case:
  name: one_cell_thick
  description: "one cell thick, grid.shape=[48,1,40]"
  expect: bounded
grid:
  shape: [48, 1, 40]
run:
  steps: 600                 # the default run's length
