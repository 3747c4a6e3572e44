# Modified MacCormack (Selle et al. 2008): forward + backward semi-Lagrangian, limited, with fallback
defaults:
  - /schema/advection/maccormack@_here_
  - _self_
name: maccormack
backtrace: rk2
velocity: maccormack  # the velocity's self-advection: semi_lagrangian | maccormack | bfecc
velocity_pressure: arrival  # the pressure along its path: arrival | trapezoidal (second order in time)
