# Exact fast solver: cosine transforms in x, y (Neumann walls) and a tridiagonal solve in z (open top)
defaults:
  - /schema/pressure/fft@_here_
  - _self_
name: fft
