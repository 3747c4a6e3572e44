# A match to target values (docs/tuning.md#targets), e.g.
#   +objective=targets +objective.values.plume_height=20 +objective.values.steam_radius=0.2
defaults:
  - /schema/objective/targets@_here_
  - _self_
name: targets
values: {}             # measure -> target value
scales: {}             # measure -> scale (default |target|, 1 for a target of 0)
weights: {}            # measure -> weight (default 1)
window: 1              # diagnostics: mean over the last `window` steps
onset_mass: 1.0        # onset_time, onset_step: steam mass at which the steam has set in
height_fraction: 0.9   # plume_height: the share of the steam below it
