# @package _global_
# Rayleigh-Benard between free-slip plates (conf/scene/rayleigh_benard_free.yaml, Ra = 2000, Pr = 1) in
# its box (conf/layout/rayleigh_benard.yaml: 32 x 1 x 16, dt = 0.05 h^2), 2304 steps (t = 0.45 d^2/kappa).
# Check (steamlab/studies/rayleigh_benard.py validation_cases): the growth rate, the slope of
# ln(kinetic_energy) / 2 over t in [0.25, 0.45], against Rayleigh's exact relation, 11.884; within 2 %.
# Alone: steamlab +validation=rayleigh_benard_free
defaults:
  - override /scene: rayleigh_benard_free
case:
  name: rayleigh_benard_free
  description: "Rayleigh-Benard between free-slip plates: the growth rate against the exact dispersion relation"
run:
  steps: 2304
output:
  fields_every: 0
