# @package _global_
# Phase change faster than the step: alpha dt = 5.  The condensed (or evaporated) fraction is
# capped at 1 (docs/model.md#phase-change-rate), so a cell never gives more vapour than it has.
case:
  name: alpha_dt_5
  description: "phase change alpha dt=5 (scene.alpha=50)"
  expect: bounded
scene:
  alpha: 50.0
run:
  steps: 600                 # the default run's length
