"""``objective=targets``: how far a run's measures are from target values given in the config
(docs/tuning.md#targets).

``objective.values`` maps a measure to its target; the loss is

    sum over measures of weight x ((measure - target) / scale)^2,

``scale`` from ``objective.scales`` (default |target|, or 1 for a target of 0) and ``weight``
from ``objective.weights`` (default 1).  The measures:

- any per-step diagnostic (``steam_mass``, ``steam_radius``, ``particle_count``, ...), as its
  mean over the run's last ``window`` steps;
- ``onset_time``: the first time ``steam_mass`` reaches ``onset_mass``; ``onset_step`` the same
  in steps (dt from the run's diagnostics);
- ``plume_height``: the height below which ``height_fraction`` of the steam lies in the last
  snapshot of ``fields.nc`` (grid units, or metres in a physical scene).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict

import numpy as np

from steamlab.core.registry import register
from steamlab.objective.measures import Outputs, onset_time, plume_height

DERIVED = ("onset_time", "onset_step", "plume_height")


@dataclass
class TargetsParams:
    name: str = "targets"
    values: Dict[str, float] = field(default_factory=dict)  # measure -> target value
    scales: Dict[str, float] = field(default_factory=dict)  # measure -> scale (default: |target|, or 1 for 0)
    weights: Dict[str, float] = field(default_factory=dict)  # measure -> weight (default 1)
    window: int = 1  # diagnostics: the mean over the run's last `window` steps
    onset_mass: float = 1.0  # steam mass at which the steam counts as set in (onset_time, onset_step)
    height_fraction: float = 0.9  # plume_height: the share of the steam below it


def _diagnostic_names() -> list[str]:
    from steamlab.records.diagnostics import NAMES

    return sorted(NAMES)


@register("objective", "targets", TargetsParams)
class Targets:
    """A match to target values of named measures: plume height, onset, steam mass, steam_radius, any diagnostic."""

    def __init__(self, params: TargetsParams, steps: int | None = None, **context) -> None:
        self.params = params
        self.steps = steps

    def check(self) -> None:
        """Refuse, before the run, targets that name no known measure or have bad scales or weights."""
        p = self.params
        known = set(_diagnostic_names()) | set(DERIVED)
        if not p.values:
            raise ValueError(
                "objective.values is empty: give target values, e.g. +objective.values.plume_height=20; "
                f"measures: {', '.join(DERIVED)} and the diagnostics {', '.join(_diagnostic_names())}"
            )
        for key in ("values", "scales", "weights"):
            bad = sorted(set(getattr(p, key)) - known)
            if bad:
                raise ValueError(
                    f"objective.{key} names unknown measure(s) {', '.join(bad)}; measures: {', '.join(DERIVED)} "
                    f"and the diagnostics {', '.join(_diagnostic_names())}"
                )
        for m, v in p.values.items():
            if not math.isfinite(v):
                raise ValueError(f"objective.values.{m}={v!r} is not allowed: a finite number")
        for m, s in p.scales.items():
            if not (math.isfinite(s) and s > 0.0):
                raise ValueError(f"objective.scales.{m}={s!r} is not allowed: a finite number > 0")
        for m, w in p.weights.items():
            if not (math.isfinite(w) and w >= 0.0):
                raise ValueError(f"objective.weights.{m}={w!r} is not allowed: a finite number >= 0")
        if p.window < 1 or (self.steps is not None and p.window > self.steps):
            raise ValueError(f"objective.window={p.window!r} is not allowed: from 1 to run.steps ({self.steps})")
        if not 0.0 < p.height_fraction < 1.0:
            raise ValueError(f"objective.height_fraction={p.height_fraction!r} is not allowed: a share in (0, 1)")
        if not (math.isfinite(p.onset_mass) and p.onset_mass > 0.0):
            raise ValueError(f"objective.onset_mass={p.onset_mass!r} is not allowed: a finite mass > 0")

    def measure(self, run: Outputs, name: str) -> float:
        """The value of measure ``name`` in the finished run ``run``."""
        p = self.params
        if name in ("onset_time", "onset_step"):
            t = onset_time(run.time, run.diagnostic("steam_mass"), p.onset_mass)
            if name == "onset_time":
                return t
            dt = float(run.time[1] - run.time[0]) if len(run.time) > 1 else float(run.time[0])
            return t / dt
        if name == "plume_height":
            return plume_height(run.z, run.last_column, p.height_fraction)
        series = run.diagnostic(name)
        return float(np.mean(series[-min(p.window, len(series)) :]))

    def score(self, run_dir: str | Path) -> dict:
        """The loss of the finished run in ``run_dir``, a term and a measured value per target."""
        p = self.params
        run = Outputs(run_dir)
        terms, measures = {}, {}
        for name, target in p.values.items():
            value = self.measure(run, name)
            scale = p.scales.get(name, abs(target) if target != 0.0 else 1.0)
            measures[name] = value
            terms[name] = ((value - target) / scale) ** 2
        weights = {m: float(p.weights.get(m, 1.0)) for m in p.values}
        loss = float(sum(weights[m] * terms[m] for m in terms))
        return {"loss": loss, "terms": terms, "weights": weights, "measures": measures, "targets": dict(p.values)}
