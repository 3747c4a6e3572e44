# @package _global_
# Rayleigh-Benard between rigid plates (conf/scene/rayleigh_benard_rigid.yaml, Ra = 1800, Pr = 1) in its
# box (conf/layout/rayleigh_benard.yaml: 32 x 1 x 16, dt = 0.05 h^2), 2304 steps (t = 0.45 d^2/kappa).
# Checks (steamlab/studies/rayleigh_benard.py validation_cases): Ra_c from the study at the scene's nz and
# 3/4 of it (each dt -> 0, then Richardson in space) against the neutral Ra of the box's wavelength,
# 1707.92, within 1 %; and the scene's growth rate against the study's at the same grid and Ra, within 1 %.
# Alone: steamlab +validation=rayleigh_benard_rigid
defaults:
  - override /scene: rayleigh_benard_rigid
case:
  name: rayleigh_benard_rigid
  description: "Rayleigh-Benard between rigid plates: the onset against the neutral Ra of the box's wavelength"
run:
  steps: 2304
output:
  fields_every: 0
