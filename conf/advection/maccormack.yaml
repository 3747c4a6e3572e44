# Modified MacCormack (Selle et al. 2008): forward + backward semi-Lagrangian, limited, with fallback
defaults:
  - /schema/advection/maccormack@_here_
  - _self_
name: maccormack
backtrace: rk2
