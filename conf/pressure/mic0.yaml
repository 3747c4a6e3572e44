# Modified incomplete Cholesky (MIC(0), Bridson 2008) preconditioned CG; tol: relative residual
defaults:
  - /schema/pressure/mic0@_here_
  - _self_
name: mic0
tol: 1.0e-6
max_iter: 1000
warm_start: true
tau: 0.97
