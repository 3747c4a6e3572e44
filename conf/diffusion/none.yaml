# No diffusion: scalars are copied unchanged
defaults:
  - none_schema
  - _self_
name: none
