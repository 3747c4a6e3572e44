# No rendering: no frames, no animation.
defaults:
  - none_schema
  - _self_
name: none
