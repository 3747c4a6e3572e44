# Perlin improved noise (2002) on the emitter; scale: feature size (cells), speed: lattice units per unit time
defaults:
  - /schema/noise/perlin@_here_
  - _self_
name: perlin
scale: 8.0
speed: 0.0
