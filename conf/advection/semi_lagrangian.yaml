# Semi-Lagrangian back-tracing (Stam 1999); interpolation: linear | monotone_cubic (Fedkiw 2001, limited)
defaults:
  - /schema/advection/semi_lagrangian@_here_
  - _self_
name: semi_lagrangian
interpolation: linear
backtrace: rk2
