# @package _global_
# Zero sources: the surface at the room's temperature and no vapour anywhere.  Nothing may
# happen: no buoyancy, no condensation, the air stays at rest, no droplets.
case:
  name: zero_sources
  description: "zero sources (surface at T_a, no vapour)"
  expect: bounded
scene:
  T_bottom: ${scene.T_a}
  T_bottom_noise: 0.0
  qv_bottom: 0.0
  qv_bottom_noise: 0.0
  qv_ambient: 0.0
run:
  steps: 600                 # the default run's length
