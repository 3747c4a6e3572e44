# Fig 3.4 with the drag exponent corrected to 1.3 (docs/model.md#fig3-4-beta); otherwise fig3_4.
# Table 3.1 values are exact.  Every other value is one the thesis leaves open;
# where it comes from is said beside it.  Units are grid units (h = 1, T_a = 1:
# the thesis is dimensionless, docs/model.md#units).
defaults:
  - /schema/scene/scene@_here_
  - override /noise@_global_.noise: none   # Table 3.1: no noise (the noise group, not scene.noise)
  - _self_
name: fig3_4_corrected
description: "Table 3.1 / Fig 3.4: rho=1, T_a=0.1, beta=1.3 (corrected, decision 4), no noise"
# --- Table 3.1 -------------------------------------------------------------
rho: 1.0            # density coefficient; divides the body forces (docs/model.md#density)
k_b: 1.5            # buoyancy coefficient (2.3)
T_a: 0.1            # ambient temperature (Table 3.1 "ambient temperature (z)", decision 3)
C_D: 0.07           # drag coefficient (2.11)
beta: 1.3           # drag exponent, the thesis's "Reynolds number" (2.11)
T_bottom: 2.0       # bottom temperature base
qv_bottom: 0.5      # bottom vapour base
qv_bottom_noise: 1.0  # bottom vapour noise amplitude: qv = 0.5 + 1.0 n, n in [0, 1] (decision 12)
# --- open values -----------------------------------------------------------
T_bottom_noise: 0.2 # the thesis says "2.0, noise" with no amplitude; 0.2 (10%) keeps the
                    # surface under-saturated everywhere (q_s(2.0) = 1.16 > 0.5, q_s(2.2) = 1.67 > 1.5)
qv_ambient: 0.0     # dry room air, so steam evaporates once mixed far enough
alpha: 1.0          # phase-change rate per unit time (decision 5): alpha dt = 0.1 per step
S_a: 600.0          # saturation q_s = S_a exp(-S_b / (T + S_s)) (2.9): the constants of fig3_1
S_b: 20.0           #   (chosen there by the mixing-line check of docs/model.md#why-steam-forms); with
S_s: 1.2            #   T_a = 0.1 the room air holds almost no vapour (q_s(0.1) ~ 0), so the
                    #   whole mixing line is supersaturated and the steam persists
Q: 0.1              # latent heat per unit condensed density: 0.2 condensed warms by 0.02
D_t: 0.02           # thermal diffusivity (h^2 / time); explicit limit h^2/(6 D) = 8.3 >> dt
D_0: 0.01           # vapour diffusivity D_v = D_0 T (2.7): 0.02 at the surface
epsilon: 0.3        # vorticity confinement (appendix A); Fedkiw et al. use O(1) in grid units
particle_mass: 0.05 # droplet mass: a few droplets per steam cell, thousands alive (thesis: 3,000-6,000)
max_particles: 400000
gravity: [0.0, 0.0, -0.01]  # droplet gravity (2.10); small: droplets of a few micrometres barely settle
wind: [0.0, 0.0, 0.0]       # external force f (2.2): none in the thesis's scenes
# noise feature size: conf/noise/perlin.yaml, scale = 8 cells (four features across 32);
# the thesis shows a few blotches across its surface
