# The old name of masked_mic0 (kept for existing configs and command lines): selects exactly masked_mic0
defaults:
  - masked_mic0
  - _self_
