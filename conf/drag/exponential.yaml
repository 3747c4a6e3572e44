# Exponential relaxation drag: exact for beta = 1, semi-implicit (rate frozen per step) otherwise; stable for any run.dt.
defaults:
  - /schema/drag/exponential@_here_
  - _self_
name: exponential
