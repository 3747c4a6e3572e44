# Time-varying Perlin noise: the pattern drifts at `speed` lattice units per unit time
defaults:
  - /schema/noise/animated@_here_
  - _self_
name: animated
scale: 8.0
speed: 0.05
