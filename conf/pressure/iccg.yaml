# Incomplete-Cholesky preconditioned CG (thesis A.3). tol: relative residual ||b - Ap|| / ||b||.
defaults:
  - /schema/pressure/iccg@_here_
  - _self_
name: iccg
tol: 1.0e-6
max_iter: 1000
warm_start: true
