# Modified incomplete Cholesky (MIC(0), Bridson 2008) preconditioned CG; tol: relative residual
defaults:
  - /schema/pressure/mic0@_here_
  - _self_
name: mic0
tol: 1.0e-6
max_iter: 1000
warm_start: true
extrapolate: true   # the warm start 2 p^n - p^(n-1), from the last two steps' pressures
tau: 0.97
