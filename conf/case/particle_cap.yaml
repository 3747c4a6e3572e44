# @package _global_
# More droplets than the cap allows: scene.max_particles = 200 with light droplets.  Condensate
# that finds no free slot stays vapour and is counted as capped_mass: no mass is dropped.
case:
  name: particle_cap
  description: "droplet cap far below demand (scene.max_particles=200)"
  expect: bounded
scene:
  max_particles: 200
  particle_mass: 0.01
run:
  steps: 600                 # the default run's length
