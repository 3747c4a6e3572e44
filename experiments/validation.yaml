# @package _global_
# validation: every validation case (conf/validation/NAME.yaml: a scene of conf/scene/validation_*.yaml
# with the grid and run length it is measured at) run once, each measured against its analytic value.
#
# Cases:      zalesak (Zalesak's slotted disk, one revolution in a held rigid rotation), settling
#             (droplets at the drag law's terminal velocity in a held uniform wind), taylor_green (an
#             inviscid Taylor-Green vortex keeps its kinetic energy), taylor_green_viscous (it decays
#             at exp(-2 nu k^2 t) between free-slip walls), blob (a supersaturated blob
#             condenses to its saturation-adjusted state in a closed box, water and heat kept),
#             rayleigh_benard_free (the growth rate between free-slip plates against Rayleigh's exact
#             relation) and rayleigh_benard_rigid (the onset between rigid plates against the neutral
#             curve; checks in steamlab/studies/rayleigh_benard.py validation_cases).
#             Another case is a conf/validation/NAME.yaml with case.name NAME, an entry in
#             steamlab/studies/validation.py CASES, and its name added to the sweep below.
# Hypothesis: each measured value is within its stated tolerance of the analytic one.
# Metric:     per case and check (summary.csv, report.md): measured, analytic, tolerance, pass/fail,
#             grid; read from the job's diagnostics.nc, fields.nc and checkpoints
#             (steamlab/studies/validation.py, docs/studies.md#validation).
# Pass rule:  every check of every case within its tolerance.
#
# Run:     steamlab -m +experiment=validation hydra/launcher=joblib
# Collect: steamlab-collect multirun/validation/<date>     (summary.csv, sweep.nc, report.md)
study: validation
defaults:
  - override /render: none   # a study measures; steamlab-render draws any run afterwards
run:                         # run.steps, run.dt and the outputs are each case's (conf/validation/)
  progress: false
hydra:
  sweep:
    dir: multirun/validation/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      +validation: zalesak,settling,taylor_green,taylor_green_viscous,blob,rayleigh_benard_free,rayleigh_benard_rigid
