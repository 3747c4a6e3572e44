# The Taylor-Green vortex in a closed box (docs/scenes.md#validation): u = U sin(pi x / Lx)
# cos(pi z / Lz), w = -U (Lz / Lx) cos(pi x / Lx) sin(pi z / Lz), sampled from a stream function so
# that it starts discretely divergence-free. Inviscid, it is a steady solution of the Euler
# equations with slip walls (the walls here hold only the normal velocity), so its kinetic energy
# stays constant: what the run loses is the velocity advection's numerical dissipation. No buoyancy
# (T stays T_a), no confinement, no droplets; a passive uniform vapour qv = 0.1 only gives the water
# budget something to count. With viscosity the decay would be exp(-2 nu (k_x^2 + k_z^2) t) only
# with free-slip walls (scene.walls), which the viscous variant needs.
defaults:
  - /schema/scene/scene@_here_
  - /layout/validation_box@_global_
  - _self_
name: validation_taylor_green
description: "an inviscid Taylor-Green vortex in a closed box: its kinetic energy should stay"
initial:
  velocity: {shape: taylor_green, plane: xz, modes: [1, 1], amplitude: 1.0}
k_b: 0.0
T_a: 1.0
qv_ambient: 0.1
D_t: 0.0
D_0: 0.0
epsilon: 0.0
nu: 0.0
terms:
  emitter: false
  particles: false
