# @package _global_
# The same diffusion with sub-stepping switched off: forward Euler would blow up, so the run is
# refused when it is built, with a message naming dt, the limit and the switch.
defaults:
  - override /diffusion: explicit
case:
  name: explicit_diffusion_refused
  description: "explicit diffusion at 18x its limit, diffusion.substep=false"
  expect: refused
scene:
  D_t: 30.0
diffusion:
  substep: false
run:
  steps: 600                 # the default run's length
