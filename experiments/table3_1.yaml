# @package _global_
# table3_1: the thesis's Table 3.1 reproduced, each qualitative claim of docs/model.md#table-3-1
# turned into a measured pass/fail statement, over five seeds.
#
# Hypothesis: steamlab with the Table 3.1 parameters shows what the thesis reports for
#             Fig 3.1-3.4 (a convection roll and a lopsided plume in fig3_1 after ~300
#             steps; fig3_2 more symmetric and with more rising steam; more steam with more
#             bottom vapour, also in the fair comparison at equal T_a; steam first at the
#             outer edges without noise).
# Metrics:    circulation_index, plume_asymmetry, steam_mass, steam_radius (diagnostics.nc),
#             averaged over step windows per run; the claims and windows are in
#             steamlab/studies/claims.py (CLAIMS["table3_1"]).
# Pass rule:  a claim passes when it holds for the mean over the seeds and in at least 80% of
#             the seeds (comparisons of two scenes pair runs by seed), under each rho reading.
#
# Run:     steamlab -m +experiment=table3_1 hydra/launcher=joblib
# Collect: steamlab-collect multirun/table3_1/<date>   (writes summary.csv, sweep.nc, report.md)
study: table3_1
defaults:
  - override /render: none   # a study measures; steamlab-render draws any run afterwards
  # the thesis's numerics (semi-Lagrangian advection, ICCG), with which docs/studies.md's figures
  # for this study were measured; steamlab's defaults are muscl and fft
  - override /advection: semi_lagrangian
  - override /pressure: iccg
scene:
  # droplet parcels of 0.25 (the scenes' 0.05 gives 5x as many): fig3_1 then keeps 4,300-5,400 live
  # droplets over steps 300-600 (seed 0), inside the thesis's 3,000-6,000 at 32^3 (docs/studies.md#table-3-1)
  particle_mass: 0.25
run:
  steps: 600
  progress: false
output:
  fields_every: 200
hydra:
  sweep:
    dir: multirun/table3_1/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      scene: fig3_1,fig3_2,fig3_3,fig3_3_lowvapour,fig3_4
      seed: 0,1,2,3,4
      # decision 2 against the thesis's own projection (docs/model.md#density); the report says
      # claim by claim which reading reproduces it
      scene.rho_reading: forces,projection
