# No emitter noise: n = 0.5 everywhere (the mean of n)
defaults:
  - none_schema
  - _self_
name: none
