# BFECC (Kim et al. 2005): back and forth error compensation, clamped to the departure neighbourhood
defaults:
  - /schema/advection/bfecc@_here_
  - _self_
name: bfecc
backtrace: rk2
