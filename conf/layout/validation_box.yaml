# @package _global_
# The closed box of the validation scenes (docs/scenes.md#validation): side walls and a lid, so
# nothing leaves and a budget closes to round-off. The command line still wins.
grid:
  sides: wall
  top: wall
