# No rendering: no frames, no animation.
defaults:
  - /schema/render/none@_here_
  - _self_
name: none
