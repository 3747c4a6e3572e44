# Physical units (SI): water at 60 C in a room at 20 C and 50% relative humidity, in a box of
# 32 cm (32^3 cells of 1 cm, conf/units/si.yaml), droplets of 5 micrometres.  Every value is a
# property of air and water (steamlab/physics/units.py), not a tuning of the picture:
#   metres, seconds, kelvin; vapour and steam in kg/m^3.
# The thesis's dimensionless scenes (fig3_*) stay the default; this one answers "what does
# 60 C water in a 20 C room look like".
defaults:
  - /schema/scene/scene@_here_
  - /units/si@_global_
  - _self_
name: physical
description: "SI: 60 C water, 20 C room at 50% RH, 5 um droplets, Buck saturation, Stokes drag"
units: SI
saturation: buck    # Buck's vapour pressure with the virial correction: IAPWS-95 to 0.15%
rho: 1.0            # the body forces below are per unit mass already
k_b: 9.81           # buoyancy (2.3): g (T - T_a) / T_a, m/s^2 (Boussinesq, ideal-gas air)
T_a: 293.15         # K: 20 C room
T_bottom: 333.15    # K: 60 C water
T_bottom_noise: 1.0 # K: the surface's temperature varies by up to 1 K
qv_bottom: ${steamlab.saturation:333.15}  # kg/m^3: the air at the surface is saturated (0.130)
qv_bottom_noise: 0.0
qv_ambient: ${steamlab.humid:293.15,0.5}  # kg/m^3: the room at 50% relative humidity (0.00866)
C_D: ${steamlab.stokes_rate:5.0e-6}       # 1/s: Stokes drag of a droplet of radius 5 um (3,260 1/s)
beta: 1.0           # Stokes drag is linear in the slip velocity
gravity: [0.0, 0.0, "${steamlab.droplet_gravity:}"]  # m/s^2: g less the air's buoyancy
alpha: 5.0          # 1/s: condensation rate; alpha dt = 0.05 per step
Q: ${steamlab.latent_heat:}  # K m^3/kg: L_v / (rho_air c_p) = 2,030: 1 g/m^3 condensed warms by 2 K
D_t: 2.2e-5         # m^2/s: thermal diffusivity of air
D_0: 8.53e-8        # m^2/(s K): D_v = D_0 T = 2.5e-5 m^2/s at 20 C, vapour in air
epsilon: 0.3        # vorticity confinement (a numerical device, dimensionless)
particle_mass: 1.0e-9   # kg of water per droplet parcel (one parcel stands for about 1,900 droplets of 5 um)
max_particles: 400000
wind: [0.0, 0.0, 0.0]
extinction: ${steamlab.mie_extinction:5.0e-6}  # m^2/kg: what 5 um droplets block per kg (300)
