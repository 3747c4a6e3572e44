# Rayleigh-Benard convection between free-slip plates (Rayleigh 1916): a layer heated from below, the
# validation of viscosity, Dirichlet plates and periodic sides together (docs/numerics.md#validation).
# The same physics as steamlab/studies/rayleigh_benard.py (Setup(walls="free_slip")), as a scene run by
# the stepper: `steamlab scene=rayleigh_benard_rigid run.steps=2304`, then the growth rate is the
# slope of ln(kinetic_energy) / 2 in diagnostics.nc once the leading mode dominates.
#
# Units: lengths in the depth d, times in d^2 / kappa, temperatures in the plates' difference dT
# (conf/layout/rayleigh_benard.yaml: h = d / 16, dt = 0.05 h^2). Then Ra = g alpha dT d^3 / (nu kappa)
# enters only through the buoyancy (2.3), B = k_b (T - T_a) / T_a = Ra Pr (T - T_a).
defaults:
  - /schema/scene/scene@_here_
  - /layout/rayleigh_benard@_global_
  - override /render@_global_.render: none   # a 1-cell-thick layer: nothing to look at
  - _self_
name: rayleigh_benard_free
description: "Rayleigh-Benard layer between free-slip plates, Pr = 1, Ra = 2000 (exact growth rate 11.884 kappa/d^2 at the box's wavelength 2 d)"
T_a: 1.0            # the mean temperature; the plates hold T_a +- dT / 2
k_b: 2000.0         # Ra Pr T_a, Ra = 2000: at k = pi / d, Pr = 1, sigma = -2 pi^2 + sqrt(Ra / 2) = 11.884 (Rayleigh 1916)
rho: 1.0
nu: 1.0             # Pr = nu / kappa = 1
D_t: 1.0            # kappa = 1 (the unit of diffusivity)
D_0: 0.0
epsilon: 0.0
qv_ambient: 0.5     # vapour as a passive tracer (no particles, no phase change): the water budget weighs it
gravity: [0.0, 0.0, 0.0]
walls:              # stress-free plates: zero w and zero du/dz, dv/dz on them
  bottom: free_slip
  top: free_slip
plates:             # the hot plate below, the cold one above (Dirichlet, held by the diffusion plugin)
  bottom: {T: 1.5}
  top: {T: 0.5}
terms:
  emitter: false    # no water surface: the bottom is the plate
  particles: false
  confinement: false
  latent_heat: false
  external_force: false
initial:            # a seed: a small warm blob; the conduction profile forms from the plates in ~0.1 d^2/kappa
  T: {shape: blob, centre: [0.25, 0.5, 0.5], radius: 0.2, amplitude: 1.0e-6, profile: gaussian}
