# @package _global_
# benard_onset: when does the domain-filling convection roll (the thesis's "Benard
# convection") set in, as the density coefficient, the ambient temperature and the
# surface's temperature noise vary?
#
# Hypothesis: a larger rho (weaker buoyancy, docs/model.md#density) delays the onset; a lower
#             T_a (stronger buoyancy, (2.3)) and more surface noise (a larger seed
#             perturbation) bring it earlier.
# Metric:     onset_step per run (sweep.nc coordinate, summary.csv column): the first step at
#             which circulation_index > 0.05 and stays above it for 20 more steps
#             (steamlab/studies.py); NaN if the roll never forms within run.steps.
# Pass rule:  the seed-mean onset step increases with scene.rho at each T_a and noise level,
#             and decreases with scene.T_bottom_noise; analysis/benard_onset.ipynb draws it.
#
# Run:     steamlab -m +experiment=benard_onset hydra/launcher=joblib
# Collect: steamlab-collect multirun/benard_onset/<date>
defaults:
  - override /render: none   # a study measures; steamlab-render draws any run afterwards
  # the thesis's numerics (semi-Lagrangian advection, ICCG), with which docs/studies.md's figures
  # for this study were measured; steamlab's defaults are muscl and fft
  - override /advection: semi_lagrangian
  - override /pressure: iccg
run:
  steps: 800
  progress: false
output:
  fields_every: 0
hydra:
  sweep:
    dir: multirun/benard_onset/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      scene.rho: 1.0,2.0,5.0
      scene.T_a: 0.5,1.0
      scene.T_bottom_noise: 0.1,0.3
      seed: 0,1
