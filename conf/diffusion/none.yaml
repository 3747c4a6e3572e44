# No diffusion: scalars are copied unchanged
defaults:
  - /schema/diffusion/none@_here_
  - _self_
name: none
