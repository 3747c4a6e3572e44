# Fractional Brownian motion: octaves of Perlin noise (scale: first octave's feature size)
defaults:
  - /schema/noise/fbm@_here_
  - _self_
name: fbm
scale: 8.0
octaves: 4
lacunarity: 2.0
gain: 0.5
speed: 0.0
