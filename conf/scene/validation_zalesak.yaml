# Zalesak's (1979) slotted disk turned once in a rigid rotation (docs/scenes.md#validation): a
# transport scheme on its own. The velocity is prescribed and held (scene.kinematic), nothing
# else acts: no buoyancy, forces, diffusion, phase change or droplets. The disk is vapour, qv = 1
# inside and 0 outside, as in Zalesak's paper: radius 0.15, centre (0.5, 0.75), slot 0.05 wide
# and 0.25 long from the disk's lower edge, turning about (0.5, 0.5). After one revolution the
# exact solution is the initial disk. The case (conf/validation/zalesak.yaml) runs it on Zalesak's
# 100 x 100 cells (x-y), two cells deep.
defaults:
  - /schema/scene/scene@_here_
  - /layout/validation_box@_global_
  - _self_
name: validation_zalesak
description: "Zalesak's slotted disk in a held rigid rotation (kinematic)"
kinematic: true
initial:
  qv: {shape: zalesak, plane: xy, centre: [0.5, 0.75, 0.5], radius: 0.15, slot: [0.05, 0.25], amplitude: 1.0}
  # one revolution in 600 steps of 0.1: omega = 2 pi / 60; rigid out to 0.42 (the disk reaches 0.40),
  # then slowing linearly to rest at the walls, so no vapour crosses them
  velocity: {shape: rotation, plane: xy, centre: [0.5, 0.5, 0.5], radius: 0.42, omega: 0.10471975511965977}
k_b: 0.0            # nothing but the held velocity
T_a: 1.0
qv_ambient: 0.0
D_t: 0.0
D_0: 0.0
epsilon: 0.0
terms:
  emitter: false    # no water surface
  particles: false  # the vapour is a passive scalar: no phase change
