# Conservative finite volumes (MUSCL, van Leer limiter, SSP-RK2) for the scalars, sub-stepped to cfl
defaults:
  - /schema/advection/muscl@_here_
  - _self_
name: muscl
cfl: 0.5
max_substeps: 64
velocity: semi_lagrangian  # the velocity's self-advection (muscl: RK2 back-trace): semi_lagrangian | maccormack | bfecc
velocity_pressure: arrival  # the pressure along its path: arrival | trapezoidal (second order in time)
