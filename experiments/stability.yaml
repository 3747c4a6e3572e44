# @package _global_
# stability: issue 7's hard cases, each one run of the whole steam model (fig3_1 on 32^3 for
# 600 steps unless the case says otherwise), with the outcome it must have.
#
# Cases:      conf/case/NAME.yaml (one per case, `+case=NAME` on its own reproduces it): CFL 5
#             with semi-Lagrangian and with muscl; explicit diffusion at 18x its limit,
#             sub-stepped and with sub-stepping off; stiff drag C_D dt = 10 with both drag
#             integrators; alpha dt = 5; T_a = 0.1 (Fig 3.3, Fig 3.4) for 1000 steps; zero
#             sources; one cell thick (ny = 1); a non-cubic grid; a droplet cap below demand;
#             solid obstacles at CFL 4 (the teacup); a strong breeze over the onsen.
# Hypothesis: every case either stays bounded (finite fields, the face CFL below run.max_cfl, the
#             water budget closed) or is refused before any work with a message naming the key.
# Metric:     per case (summary.csv, report.md): steps run of those asked, the maximum speed
#             (cells per unit time) and face CFL over the run, the largest |water_budget_error|,
#             the droplets at the end, the outcome (bounded / refused / stopped, with the
#             message) and whether it is the expected one (case.expect).
#             See steamlab/studies.py (stability_collect).
# Pass rule:  every case has its expected outcome, and a bounded case's largest
#             |water_budget_error| is below its case.budget_tol (1e-8: the budget closes to
#             round-off, or to implicit diffusion's CG tolerance; semi-Lagrangian advection,
#             which does not conserve mass, is reported and not checked).
#
# Run:     steamlab -m +experiment=stability hydra/launcher=joblib
# Collect: steamlab-collect multirun/stability/<date>     (summary.csv, sweep.nc, report.md)
study: stability
defaults:
  - override /render: none   # a study measures; steamlab-render draws any run afterwards
run:                         # run.steps is each case's (a sweep's params come before the
  progress: false            # experiment in the overrides, so a value here would win over them)
output:
  fields_every: 0
hydra:
  sweep:
    dir: multirun/stability/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      +case: cfl5_semi_lagrangian,cfl5_muscl,explicit_diffusion_substep,explicit_diffusion_refused,stiff_drag_exponential,stiff_drag_explicit,alpha_dt_5,strong_buoyancy_fig3_3,strong_buoyancy_fig3_4,zero_sources,one_cell_thick,non_cubic,particle_cap,solids_cfl4,strong_breeze
