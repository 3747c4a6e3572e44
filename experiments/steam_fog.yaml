# @package _global_
# steam_fog: does steamlab's steam obey the mixing-line criterion of steam fog (Saunders 1964,
# "Sea smoke and steam fog")?  Saturated air over water at T_w mixes with room air at T_r and
# relative humidity RH; steam can form only when the straight mixing line from
# (T_w, q_s(T_w)) to (T_r, RH q_s(T_r)) crosses the saturation curve, i.e. when the room is at
# least dT* = T_w - T_r colder than the water (steamlab/physics/saturation.py mixing_line_onset,
# with steamlab's own saturation law, Buck's).
#
# Hypothesis: with scene=physical, a run makes steam when T_w - T_r > dT* and none when
#             T_w - T_r < dT*, so the onset difference it shows is within 2 K of dT* at every
#             water temperature and humidity.
# Metric:     per run, the condensed fraction: the water condensed into droplets over the last
#             two thirds of the run divided by the vapour the water gave over the same steps
#             (diagnostics condensed_mass, water_emitted).  Steam forms when the fraction is at
#             least 1e-5 in each half of that window (steamlab/studies/steam_fog.py).  Per
#             (T_w, RH): the onset bracket (the largest difference without steam, the smallest
#             with) and its midpoint; the same bracket for any condensation at all; and how many
#             pass at ten times the threshold.
# Pass rule:  the bracket lies within 2 K of dT*, the runs are monotone (no steam at a smaller
#             difference than a room without steam), for every (T_w, RH).
#
# The sweep: water at 30, 50 and 70 C, rooms at 30% and 70% RH, each room placed `offset`
# kelvin colder than the predicted onset room (steamlab.fog_room), offsets -2.5 to 2.5 K in
# steps of 1 K: 36 jobs.  Rooms half a kelvin either side of dT* are the closest, so no room
# sits on the onset itself; the collector recomputes dT* and measures the onset from the runs
# alone.
#
# Overrides of scene=physical, each needed for a fair test:
# - T_bottom_noise 0: with 1 K of surface noise and qv_bottom fixed, the warm patches are
#   unsaturated and the mixing line's start is not (T_w, q_s(T_w)).  Without noise a uniform
#   surface drives no flow at all (the buoyancy is horizontally uniform and the projection
#   removes it), so
# - the water is a round pool (radius 0.3 of the box) on a dry floor: its plume mixes the air;
# - qv_bottom follows T_bottom (saturated at every swept T_w), qv_ambient follows T_a and RH;
# - particle_mass 1e-12 kg (about 2 droplets of 5 um per parcel, the scene has 1e-9): the 1e-5
#   threshold is then at least 30 parcels per half-window (30 C water at 70% RH gives the least
#   vapour), not 0.03, so the stochastic spawning
#   of parcels (docs/model.md#particle-mass) cannot decide the onset.
# - a 16 cm box of 1 cm cells (16^3) for 300 steps of 10 ms: the plume reaches the top in about
#   1 s, the first 100 steps are the transient.
#
# Run:     steamlab -m +experiment=steam_fog hydra/launcher=joblib
# Collect: steamlab-collect multirun/steam_fog/<date>   (summary.csv, sweep.nc, report.md)
study: steam_fog
defaults:
  - override /scene: physical
  - override /render: none   # a study measures; steamlab-render draws any run afterwards
grid:
  shape: [16, 16, 16]
run:
  steps: 300
  progress: false
output:
  fields_every: 0
scene:
  T_bottom_noise: 0.0
  qv_bottom: ${steamlab.saturation:${scene.T_bottom}}
  # the study's keys steam_fog.rh and steam_fog.offset come from the sweep (missing: fog_room says so)
  T_a: ${steamlab.fog_room:${scene.T_bottom},${oc.select:steam_fog.rh,missing},${oc.select:steam_fog.offset,missing}}
  qv_ambient: ${steamlab.humid:${scene.T_a},${oc.select:steam_fog.rh,missing}}
  particle_mass: 1.0e-12
  water:
    shape: cylinder
    centre: [0.5, 0.5]
    radius: 0.3
hydra:
  sweep:
    dir: multirun/steam_fog/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      # the study's own keys (steam_fog.rh, steam_fog.offset) are not steamlab's: the sweep adds them
      scene.T_bottom: 303.15,323.15,343.15
      +steam_fog.rh: 0.3,0.7
      +steam_fog.offset: -2.5,-1.5,-0.5,0.5,1.5,2.5
