# Forward-Euler drag: first order; refuses scene.C_D * run.dt > max_kdt for beta = 1 (unstable above 2).
defaults:
  - explicit_schema
  - _self_
name: explicit
max_kdt: 1.0
