# Multigrid-preconditioned CG on the masked matrix: mgpcg's V-cycle on levels that see the solids (scene.solids)
defaults:
  - /schema/pressure/masked_mgpcg@_here_
  - _self_
name: masked_mgpcg
tol: 1.0e-6
max_iter: 500
warm_start: true
extrapolate: true   # the warm start 2 p^n - p^(n-1), from the last two steps' pressures
smoothing: 2
boundary_sweeps: 1   # extra sweeps of only the rows beside solids, before and after each coarse correction
coarse_sweeps: 20
