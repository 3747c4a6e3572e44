# Red-black SOR (matrix-free, every boundary kind); omega null = the grid's optimum. tol: relative residual ||b - Ap|| / ||b||.
defaults:
  - /schema/pressure/sor@_here_
  - _self_
name: sor
tol: 1.0e-6
max_iter: 2000
warm_start: true
extrapolate: true   # the warm start 2 p^n - p^(n-1), from the last two steps' pressures
omega: null
check_every: 10
