# Modified-IC(0)-preconditioned CG on the masked matrix: the solver that honours solid obstacles (scene.solids)
defaults:
  - /schema/pressure/masked_mic0@_here_
  - _self_
name: masked_mic0
tol: 1.0e-6
max_iter: 2000
warm_start: true
extrapolate: true   # the warm start 2 p^n - p^(n-1), from the last two steps' pressures
tau: 0.97              # modified IC(0) (Bridson 2008); 0: plain IC(0)
