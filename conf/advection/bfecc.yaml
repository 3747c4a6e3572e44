# BFECC (Kim et al. 2005): back and forth error compensation, clamped to the departure neighbourhood
defaults:
  - /schema/advection/bfecc@_here_
  - _self_
name: bfecc
backtrace: rk2
velocity: bfecc  # the velocity's self-advection: semi_lagrangian | maccormack | bfecc
velocity_pressure: arrival  # the pressure along its path: arrival | trapezoidal (second order in time)
