# Weighted Jacobi iteration (matrix-free, every boundary kind); slow, a reference. tol: relative residual ||b - Ap|| / ||b||.
defaults:
  - /schema/pressure/jacobi@_here_
  - _self_
name: jacobi
tol: 1.0e-6
max_iter: 10000
warm_start: true
extrapolate: true   # the warm start 2 p^n - p^(n-1), from the last two steps' pressures
omega: 0.95
check_every: 10
