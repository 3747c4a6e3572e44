# Multigrid-preconditioned CG (McAdams, Sifakis, Teran 2010; every boundary kind). tol: relative residual ||b - Ap|| / ||b||.
defaults:
  - /schema/pressure/mgpcg@_here_
  - _self_
name: mgpcg
tol: 1.0e-6
max_iter: 200
warm_start: true
extrapolate: true   # the warm start 2 p^n - p^(n-1), from the last two steps' pressures
smoothing: 2
coarse_sweeps: 20
