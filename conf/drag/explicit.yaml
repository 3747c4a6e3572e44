# Forward-Euler drag: first order; refuses scene.C_D * run.dt > max_kdt for beta = 1 (unstable above 2).
defaults:
  - /schema/drag/explicit@_here_
  - _self_
name: explicit
max_kdt: 1.0
