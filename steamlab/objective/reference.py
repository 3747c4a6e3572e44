"""``objective=reference``: how far a run is from a reference run (docs/tuning.md#reference).

Four terms, each relative to the reference's own scale, so that 0 is a perfect match and 1 is
an error as large as the quantity itself:

- ``profile``: the steam profile P(t, z) (horizontal mean of the steam density per layer, every
  saved snapshot after the start): ||P - P_ref|| / ||P_ref|| over the reference's snapshots;
- ``width``: the plume width, the diagnostic ``steam_radius`` over every step, as a relative RMS
  difference;
- ``onset``: |t_on - t_on,ref| / T_ref, t_on the first time ``steam_mass`` reaches
  ``onset_fraction`` of the reference's largest steam mass, T_ref the reference's duration;
- ``mass``: ``steam_mass`` over every step, as a relative RMS difference.

loss = sum of weight x term.  The run is compared at the reference's times: its diagnostics
interpolated linearly onto the reference's steps, its snapshots taken at the reference's
snapshot times (so it must save fields then: :meth:`Reference.check` says which
``output.fields_every`` and ``run.steps`` it needs), and, where the grids differ in height,
its profile interpolated onto the reference's layer centres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from steamlab.core.registry import register
from steamlab.objective.measures import Outputs, matching, onset_time, relative_rms, snapshot_steps

TERMS = ("profile", "width", "onset", "mass")


@dataclass
class ReferenceParams:
    name: str = "reference"
    target: str = ""  # the reference run's directory (its diagnostics.nc and fields.nc)
    weight_profile: float = 1.0
    weight_width: float = 1.0
    weight_onset: float = 1.0
    weight_mass: float = 1.0
    onset_fraction: float = 0.1  # the steam sets in when its mass reaches this share of the reference's largest


@register("objective", "reference", ReferenceParams)
class Reference:
    """A match to a reference run: steam profile over height and time, plume width, onset, steam mass."""

    def __init__(
        self,
        params: ReferenceParams,
        steps: int | None = None,
        dt: float | None = None,
        fields_every: int | None = None,
        **context,
    ) -> None:
        self.params = params
        self.steps, self.dt, self.fields_every = steps, dt, fields_every
        self._target: Outputs | None = None

    def weights(self) -> dict[str, float]:
        p = self.params
        return {t: float(getattr(p, f"weight_{t}")) for t in TERMS}

    def target(self) -> Outputs:
        if self._target is None:
            self._target = Outputs(Path(self.params.target).expanduser(), "objective.target")
        return self._target

    def check(self) -> None:
        """Refuse, before the run, a reference this run cannot be scored against."""
        p = self.params
        if not p.target:
            raise ValueError("objective.target is not set: give the reference run's directory (objective.target=DIR)")
        if not Path(p.target).expanduser().is_dir():
            raise ValueError(f"objective.target={p.target!r} is not a directory: give a finished run's directory")
        w = self.weights()
        if not all(math.isfinite(v) and v >= 0.0 for v in w.values()) or sum(w.values()) <= 0.0:
            raise ValueError(
                "objective.weight_profile, weight_width, weight_onset and weight_mass must be finite and >= 0, "
                f"not all 0; got {w}"
            )
        if not 0.0 < p.onset_fraction < 1.0:
            raise ValueError(f"objective.onset_fraction={p.onset_fraction!r} is not allowed: a share in (0, 1)")
        try:
            ref = self.target()
        except (FileNotFoundError, ValueError, KeyError) as exc:
            raise ValueError(f"objective.target={p.target!r}: {exc}") from None
        for name in ("steam_mass", "steam_radius"):
            if name not in ref.series:
                raise ValueError(f"objective.target={p.target!r}: its diagnostics.nc has no {name}")
        if not ref.diagnostic("steam_mass").max() > 0.0:
            raise ValueError(f"objective.target={p.target!r} has no steam: there is nothing to match")
        if self.steps is None or self.dt is None or self.fields_every is None:
            return
        end = self.steps * self.dt
        tol = 1e-6 * max(1.0, abs(end))
        if end < ref.time[-1] - tol:
            need = math.ceil(ref.time[-1] / self.dt - 1e-9)
            raise ValueError(
                f"objective=reference: the run ends at time {end:g} (run.steps={self.steps}), before the "
                f"reference's end at {ref.time[-1]:g}; set run.steps={need} or more"
            )
        saved = np.asarray(snapshot_steps(self.steps, self.fields_every), dtype=np.float64) * self.dt
        want = ref.snap_time[1:]
        missing = want[matching(saved, want, tol) < 0]
        if len(missing):
            ref_steps = ", ".join(str(int(s)) for s in ref.snap_step)
            raise ValueError(
                f"objective=reference: the reference saved its fields at steps {ref_steps}; this run "
                f"(output.fields_every={self.fields_every}, run.dt={self.dt:g}) saves none at time(s) "
                f"{', '.join(f'{t:g}' for t in missing[:5])}; give it the reference's output.fields_every and run.dt"
            )

    def score(self, run_dir: str | Path) -> dict:
        """The loss of the finished run in ``run_dir`` and its four terms."""
        ref, run = self.target(), Outputs(run_dir)
        tol = 1e-6 * max(1.0, float(abs(ref.time[-1])))
        if run.time[-1] < ref.time[-1] - tol:
            raise ValueError(
                f"the run in {run.dir} ends at time {run.time[-1]:g}, before the reference's {ref.time[-1]:g}"
            )
        terms = {}
        at = ref.snap_time[1:]  # the start is the same in every run: no information
        idx = matching(run.snap_time, at, tol)
        if (idx < 0).any():
            raise ValueError(f"the run in {run.dir} saved no fields at the reference's time(s) {at[idx < 0]}")
        prof = run.profile[idx]
        if len(run.z) != len(ref.z) or not np.allclose(run.z, ref.z):
            prof = np.stack([np.interp(ref.z, run.z, row) for row in prof])
        terms["profile"] = relative_rms(prof, ref.profile[1:])

        def along(name):
            return np.interp(ref.time, run.time, run.diagnostic(name))

        terms["width"] = relative_rms(along("steam_radius"), ref.diagnostic("steam_radius"))
        m_ref = ref.diagnostic("steam_mass")
        threshold = self.params.onset_fraction * float(m_ref.max())
        t_ref = onset_time(ref.time, m_ref, threshold)
        t_run = onset_time(ref.time, along("steam_mass"), threshold)
        terms["onset"] = abs(t_run - t_ref) / float(ref.time[-1])
        terms["mass"] = relative_rms(along("steam_mass"), m_ref)
        w = self.weights()
        loss = float(sum(w[t] * terms[t] for t in TERMS))
        return {
            "loss": loss,
            "terms": {t: float(v) for t, v in terms.items()},
            "weights": w,
            "measures": {"onset_time": t_run, "onset_time_target": t_ref, "onset_threshold": threshold},
            "target": str(Path(self.params.target).expanduser().resolve()),
        }
