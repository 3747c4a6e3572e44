# @package _global_
# The box scene=onsen is made for: wide and open at its sides, so that the breeze blows in at
# x = 0 and out at x = Lx.  The command line still wins.
grid:
  shape: [64, 32, 32]
  sides: open
