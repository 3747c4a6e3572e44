# A match to a reference run (docs/tuning.md#reference): +objective=reference objective.target=RUN_DIR
defaults:
  - /schema/objective/reference@_here_
  - _self_
name: reference
target: ""             # the reference run's directory (diagnostics.nc, fields.nc)
weight_profile: 1.0    # steam profile over height and time
weight_width: 1.0      # plume width (steam_radius)
weight_onset: 1.0      # the time the steam sets in
weight_mass: 1.0       # steam mass over time
onset_fraction: 0.1    # set in: steam mass at this share of the reference's largest
