# The viscous Taylor-Green vortex with free-slip walls (docs/scenes.md#validation): the vortex of
# validation_taylor_green, slow (U = 0.01, so the velocity advection's numerical dissipation, about
# U h / 2, is 1% of nu) and viscous (nu = 0.5 h^2 / time: nu dt / h^2 = 0.05, inside the explicit
# limit 1/6). With free-slip walls (scene.walls: zero normal velocity, no shear stress) each Fourier
# mode of the vortex satisfies the wall conditions, so it decays exactly as exp(-nu k^2 t) and its
# kinetic energy as exp(-2 nu (k_x^2 + k_z^2) t). No-slip walls would not keep that solution.
defaults:
  - /scene/validation_taylor_green@_here_
  - _self_
name: validation_taylor_green_viscous
description: "a viscous Taylor-Green vortex decaying at exp(-2 nu k^2 t) between free-slip walls"
initial:
  velocity: {shape: taylor_green, plane: xz, modes: [1, 1], amplitude: 0.01}
nu: 0.5
walls: {sides: free_slip, bottom: free_slip, top: free_slip}
