# Droplets settling in a uniform wind (docs/scenes.md#validation): a block of 27 droplets released
# at rest into air moving at U = 0.5 along x (prescribed and held: scene.kinematic, periodic sides).
# Drag (2.10)-(2.11) in steamlab's form (docs/model.md#drag-sign), dv/dt = -C_D |v - u|^(beta - 1)
# (v - u) + g, brings each droplet to the air's velocity plus the terminal slip where drag balances
# gravity: v = (U, 0, -(|g| / C_D)^(1 / beta)) = (0.5, 0, -0.0587) for C_D = 2, beta = 1.3 (the
# thesis's exponent), g = -0.05. The relaxation rate near it is beta C_D |slip|^(beta - 1) = 1.1 per
# unit time, so 30 time units leave e^-33 of the initial slip. No phase change (alpha = 0), so the
# droplets keep their mass.
defaults:
  - /schema/scene/scene@_here_
  - /layout/validation_periodic@_global_
  - _self_
name: validation_settling
description: "droplets reaching the drag law's terminal velocity in a held uniform wind"
kinematic: true
initial:
  velocity: {shape: uniform, velocity: [0.5, 0.0, 0.0]}
droplets:
  - {position: [0.5, 0.5, 0.8], velocity: [0.0, 0.0, 0.0], mass: 0.01, count: [3, 3, 3], size: [0.5, 0.5, 0.1]}
C_D: 2.0
beta: 1.3
gravity: [0.0, 0.0, -0.05]
alpha: 0.0          # no phase change: the droplets neither grow nor evaporate
k_b: 0.0
T_a: 1.0
qv_ambient: 0.0
D_t: 0.0
D_0: 0.0
epsilon: 0.0
terms:
  emitter: false
