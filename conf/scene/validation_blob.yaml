# A supersaturated blob condensing in a closed box (docs/scenes.md#validation): room air at T_a = 1
# with qv_ambient = 0.05 (q_s(1) = 0.0679: under-saturated), and a top-hat sphere of vapour 0.4
# above it (radius 0.25 of the box, at its centre). fig3_1's saturation law and latent heat. The
# phase change is fast (alpha dt = 1: each step condenses the whole excess over q_s at the step's
# temperature), so within a few steps every cell of the blob sits at the saturation-adjusted state
# q_v + q_c = q_v0, T = T_0 + Q q_c, q_v = q_s(T), which the collector solves per cell from the
# fields at t = 0. The latent heat then lifts the blob (buoyancy on), slowly. Closed box, no water
# surface: the water (vapour + droplets) and the liquid-water temperature sum(T) - Q m_droplets / h^3
# are kept to round-off.
defaults:
  - /schema/scene/scene@_here_
  - /layout/validation_box@_global_
  - _self_
name: validation_blob
description: "a supersaturated vapour blob condensing in a closed box"
initial:
  qv: {shape: blob, profile: tophat, centre: [0.5, 0.5, 0.5], radius: 0.25, amplitude: 0.4}
T_a: 1.0
qv_ambient: 0.05
k_b: 1.5
C_D: 0.07
beta: 1.3
alpha: 10.0         # alpha dt = 1 at dt = 0.1 (decision 5): the whole excess each step
S_a: 600.0          # fig3_1's saturation constants (docs/model.md#units)
S_b: 20.0
S_s: 1.2
Q: 0.1
D_t: 0.02
D_0: 0.01
epsilon: 0.0
particle_mass: 0.002  # small parcels: the condensed mass comes in fine quanta (decision 6)
gravity: [0.0, 0.0, -0.01]
terms:
  emitter: false
