# steamlab's primary config.  `steamlab` with no arguments runs the thesis's Fig 3.1
# scene on a 32^3 grid.  Every group below is a plugin kind (conf/<group>/<name>.yaml
# is steamlab/<group>/<name>.py); the keys after the defaults are typed by
# steamlab.core.config.Config, so a misspelt key or a wrong type fails before the run.
# advection=muscl and pressure=fft are the defaults because they sit on the Pareto fronts
# of the speed-against-error study (docs/studies.md#speed-vs-error); the thesis's semi_lagrangian and iccg
# are one override away, and the Table 3.1 and Benard studies pin them.
defaults:
  - config_schema
  - advection: muscl
  - diffusion: explicit
  - pressure: fft
  - noise: perlin
  - drag: exponential
  - render: raycast
  - scene: fig3_1          # after the plugin groups, so a scene may override them (fig3_4: noise=none)
  - _self_

# grid: the schema's defaults (steamlab/config.py GridConfig), not set here, so that a scene's
# layout (conf/layout/) or units preset (conf/units/) may change them; the command line still wins:
#   shape: [32, 32, 32]   [nx, ny, nz]; arrays are (z, y, x)
#   h: 1.0                cell size (grid units)
#   sides: wall           wall | periodic | open
#   top: open             open | wall

run:
  steps: 600            # the thesis's claims concern steps 300 and 500
  # dt: 0.1 grid units by default (CFL about 0.5 in fig3_1); a scene's units preset may change it
  progress: true
  compile_helper: true  # first run: a second process compiles kernels alongside (docs/performance.md#start-up)
  numba_threads: 0
  check_every: 1         # steps between the NaN/Inf and blow-up checks
  max_cfl: 50.0          # blow-up: a face CFL above this stops the run (0: off)
  resume: null          # a checkpoint (or a run directory: its latest) to continue from

output:
  fields_every: 50
  frames_every: 10
  checkpoint_every: 0   # steps between checkpoints (0: none)
  fields_precision: run # fields.nc in run.precision (run) or float32 (docs/outputs.md#fields)

seed: 0

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    name: steamlab   # the log is steamlab.log in the run's directory
    chdir: false
