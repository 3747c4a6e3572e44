# Forward-Euler diffusion, sub-stepped to dt <= safety * h^2 / (6 D_max), at most max_substeps sub-steps
defaults:
  - /schema/diffusion/explicit@_here_
  - _self_
name: explicit
substep: true
safety: 0.9
max_substeps: 64
