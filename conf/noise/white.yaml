# White noise: an independent uniform value per block of scale x scale cells
defaults:
  - /schema/noise/white@_here_
  - _self_
name: white
scale: 1.0
