# @package _global_
# CFL 5 and more with the default muscl advection: run.dt = 0.9 (face CFL up to 7 measured;
# muscl's plume is slower than semi-Lagrangian's at the same dt).  It sub-steps to
# CFL <= advection.cfl (0.5) inside each step, up to advection.max_substeps, so it stays a
# conservative, bounded scheme.
defaults:
  - override /diffusion: implicit
case:
  name: cfl5_muscl
  description: "CFL 5 to 7, muscl sub-stepping (run.dt=0.9)"
  expect: bounded
run:
  dt: 0.9
  steps: 67                  # t = 60
