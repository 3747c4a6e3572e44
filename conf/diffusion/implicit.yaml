# Theta-scheme diffusion (theta 1: backward Euler, 0.5: Crank-Nicolson), Jacobi-preconditioned CG to tol
defaults:
  - /schema/diffusion/implicit@_here_
  - _self_
name: implicit
theta: 1.0
tol: 1.0e-10
max_iter: 500
