# Incomplete-Cholesky preconditioned CG (thesis A.3). tol: relative residual ||b - Ap|| / ||b||.
defaults:
  - /schema/pressure/iccg@_here_
  - _self_
name: iccg
tol: 1.0e-6
max_iter: 1000
warm_start: true
extrapolate: true   # the warm start 2 p^n - p^(n-1), from the last two steps' pressures
