# Semi-Lagrangian back-tracing (Stam 1999); interpolation: linear | monotone_cubic (Fedkiw 2001, limited)
defaults:
  - semi_lagrangian_schema
  - _self_
name: semi_lagrangian
interpolation: linear
backtrace: rk2
