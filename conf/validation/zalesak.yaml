# @package _global_
# Zalesak's slotted disk, one revolution (conf/scene/validation_zalesak.yaml) on Zalesak's grid of
# 100 x 100 cells (two deep), 600 steps of 0.1 (CFL 0.42 at the disk's outer edge).
# Checks (steamlab/studies/validation.py CASES["zalesak"]): the L1 error against the exact disk
# turned by omega t, the vapour's mass, and its bounds [0, 1].
# Alone: steamlab +validation=zalesak
defaults:
  - override /scene: validation_zalesak
case:
  name: zalesak
  description: "Zalesak's slotted disk, one revolution in a held rigid rotation"
grid:
  shape: [100, 100, 2]
run:
  steps: 600
  dt: 0.1
output:
  fields_every: 0       # fields.nc: t = 0 and the last step
