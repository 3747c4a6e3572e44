# @package _global_
# SI units for a scene in physical units (scene=physical includes this): cells of 1 cm and
# steps of 10 ms.  The command line still wins: `steamlab scene=physical grid.h=0.005`.
grid:
  h: 0.01        # m
run:
  dt: 0.01       # s: CFL about 0.5 for a plume of 0.5 m/s in 1 cm cells
