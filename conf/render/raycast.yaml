# Single-scattering ray caster of the steam (sun + transmittance volume, sky, water floor); see steamlab/render/raycast.py.
defaults:
  - /schema/render/raycast@_here_
  - _self_
name: raycast
width: 384                       # pixels
height: 384
camera: [0.5, -1.1, 0.62]        # position, as fractions of the domain extent (x, y, z)
target: [0.5, 0.5, 0.42]         # look-at point, fractions of the extent
fov: 45.0                        # vertical field of view, degrees
light_dir: [-0.6, 0.35, 0.72]    # toward the sun (normalised): left, behind the steam, above
light: [30.0, 28.8, 27.0]        # sun irradiance, RGB
ambient: [1.8, 2.2, 3.0]         # sky fluence, RGB, scattered with phase 1/(4 pi)
g: 0.85                          # Henyey-Greenstein asymmetry (forward scattering)
extinction: null                 # sigma_t per unit steam density per unit length; null: scene.extinction
albedo: 0.99                     # single-scattering albedo
step: 1.0                        # ray-march step, render cells
upsample: 1                      # render grid refinement for droplet splatting (integer >= 1)
min_transmittance: 0.005         # early ray termination
exposure: 1.0
background_top: [0.55, 0.66, 0.8]      # sky radiance at the top image row
background_bottom: [0.84, 0.87, 0.9]   # ... and at the bottom row
water: [0.008, 0.012, 0.016]     # Lambertian reflectance of the water floor z = 0
solid_color: [0.75, 0.72, 0.68]  # Lambertian reflectance of the solid obstacles (the solid mask's cells)
gamma: 2.2
