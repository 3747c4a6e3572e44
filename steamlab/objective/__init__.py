"""Plugin kind ``objective``: a run's loss against a target, for tuning (docs/tuning.md#objectives).

An objective is chosen with ``+objective=NAME`` (it is not in the default config: a plain run
scores nothing).  It is built with the run and checks, before any step, that it can score it
(:meth:`check`: the target exists, the run reaches the target's times, ...).  When the run
completes, :meth:`score` reads the run's own files (``diagnostics.nc``, ``fields.nc``) and
returns ``{"loss": float, "terms": {...}, "measures": {...}}``; ``result.json`` records it as
``objective`` and ``loss``, and the run's main returns the loss, which Hydra's sweepers read
(``hydra/sweeper=optuna``).  Lower is better; 0 is a perfect match.

- ``reference``: a match to a reference run (steam-density profile over height and time, plume
  width, onset time, steam mass);
- ``targets``: a match to target values of named measures given in the config.

The measures both use are in :mod:`steamlab.objective.measures`.
"""
