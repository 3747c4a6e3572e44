# @package _global_
# CFL 5 with semi-Lagrangian advection: run.dt = 0.6, six times the default, so the plume's
# fastest faces move up to 5 cells a step (5.2 measured).  Semi-Lagrangian advection is unconditionally
# stable (it interpolates, never extrapolates); implicit diffusion takes any dt.
defaults:
  - override /advection: semi_lagrangian
  - override /diffusion: implicit
case:
  name: cfl5_semi_lagrangian
  description: "CFL 5, semi-Lagrangian (run.dt=0.6)"
  expect: bounded
  budget_tol: null           # semi-Lagrangian advection does not conserve mass: reported, not checked
run:
  dt: 0.6
  steps: 100                 # t = 60, the default run's model time
