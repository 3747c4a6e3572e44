# No emitter noise: n = 0.5 everywhere (the mean of n)
defaults:
  - /schema/noise/none@_here_
  - _self_
name: none
