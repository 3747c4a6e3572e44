# @package _global_
# smoke_sweep: a seconds-long multirun that exercises sweeping and collection end to end.
#
# Hypothesis: rho damps the flow (docs/model.md#density: the body forces are divided by rho).
# Metric:     max_speed at the last step, per run (summary.csv column max_speed, or
#             sweep.nc max_speed.isel(step=-1)), grouped by scene.rho over the seeds.
# Pass rule:  for every seed, max_speed(rho=5) < max_speed(rho=1).
#
# Run:     steamlab -m +experiment=smoke_sweep [hydra/launcher=joblib]
# Collect: steamlab-collect <the sweep dir printed by Hydra>
grid:
  shape: [10, 8, 12]
run:
  steps: 20
  progress: false
output:
  fields_every: 10
hydra:
  sweep:
    dir: multirun/smoke_sweep/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      scene.rho: 1.0,5.0
      seed: 0,1
