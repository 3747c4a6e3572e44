# @package _global_
# Periodic sides and a lid for the settling-droplet scene (docs/scenes.md#validation): a uniform
# wind may blow through the sides. The command line still wins.
grid:
  sides: periodic
  top: wall
