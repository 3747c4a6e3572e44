# @package _global_
# speed_vs_error: what each advection scheme and pressure solver costs per step of the full
# steam model (fig3_1, particles and all) and how far its fields end from a reference.
#
# Hypothesis: the higher-order advection schemes (maccormack, bfecc, muscl) end nearer the
#             reference than semi_lagrangian but cost more per step; the pressure solvers
#             differ in time per step much more than in error (all solve to 1e-6 or better);
#             the defaults (muscl, fft) sit on the Pareto front of (time, error).
# Reference:  the job `reference`, run by the callback below before the sweep's jobs: the same
#             command line without its sweeps, 2x finer over the same air (grid.h / 2; the
#             surface layer stays one cell, so the grid starts half a coarse cell higher and
#             is [64, 64, 63]: the water surface and the top are where they are at 32^3),
#             run.dt / 2 for run.steps x 2 steps (the same end time), the per-cell parameters
#             rescaled (scene.epsilon x 2, so epsilon h stays; scene.particle_mass / 8, so as
#             many droplets per cell), pressure=fft (exact to round-off) and advection=bfecc
#             (second order, the most accurate on the analytic case of
#             steamlab-bench --speed-vs-error). See steamlab/studies.py (reference_overrides).
# Metric:     per job (summary.csv, sweep.nc along run): error_temperature and error_vapor, the
#             RMS difference of the last snapshot from the reference averaged 2:1, over the
#             air cells (the surface layer left out), relative to the reference's RMS change
#             since the start; error, their mean; seconds_per_step, the job's median seconds per
#             step; pareto, not dominated in (seconds_per_step, error). See
#             steamlab/studies.py (speed_vs_error_collect).
# Pass rule:  the default choices are on the Pareto front (report.md says whether they are).
#             Caveat: the droplets are random, so coarse and fine runs condense in different
#             cells (seed=0,1 on the command line measures that floor); errors nearer to each
#             other than that floor do not rank the schemes.
#
# Run:     steamlab -m +experiment=speed_vs_error hydra/launcher=joblib
#          (16 jobs of 32^3 x 50 steps and two of 64 x 64 x 63 x 100 steps; add e.g.
#          diffusion=explicit,implicit or seed=0,1 to sweep more; a smaller test:
#          grid.shape=[16,16,16] run.steps=40)
# Collect: steamlab-collect multirun/speed_vs_error/<date>   (summary.csv, sweep.nc, report.md)
# Draw:    STEAMLAB_SWEEP=multirun/speed_vs_error/<date> jupyter nbconvert --execute analysis/speed_vs_error.ipynb
study: speed_vs_error
defaults:
  - override /render: none   # a study measures; steamlab-render draws any run afterwards
grid:
  shape: [32, 32, 32]
run:
  steps: 50                  # t = 5: later the plume's turbulence makes two fine references disagree
  progress: false
output:
  fields_every: 0            # step 0 and the last step: the fields the errors compare
hydra:
  sweep:
    dir: multirun/speed_vs_error/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      advection: semi_lagrangian,maccormack,bfecc,muscl
      pressure: iccg,mic0,mgpcg,fft
  callbacks:
    speed_vs_error_reference:
      _target_: steamlab.studies.ReferenceRun
      refine: 2
      choices: [pressure=fft, advection=bfecc]
      check: [pressure=fft, advection=muscl]   # a second reference: how far the first can be trusted
