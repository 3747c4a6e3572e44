# Semi-Lagrangian back-tracing (Stam 1999); interpolation: linear | monotone_cubic (Fedkiw 2001, limited)
defaults:
  - /schema/advection/semi_lagrangian@_here_
  - _self_
name: semi_lagrangian
interpolation: linear
backtrace: rk2
velocity: semi_lagrangian  # the velocity's self-advection: semi_lagrangian | maccormack | bfecc
velocity_pressure: arrival  # the pressure along its path: arrival | trapezoidal (second order in time)
