"""What an objective measures in a run's outputs (docs/tuning.md#measures).

Every measure is read from the files a run writes, so it can score any finished run:

- the steam profile P(t, z): the horizontal mean of the steam density (droplet water per h^3)
  in each layer of every saved snapshot of ``fields.nc``;
- a diagnostic's time series from ``diagnostics.nc`` (``steam_mass``, ``steam_radius``, ...);
- the onset time: the first model time at which ``steam_mass`` reaches a given mass;
- the plume height: the height below which a given share of the steam lies (last snapshot).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

DIAGNOSTICS = "diagnostics.nc"
FIELDS = "fields.nc"


class Outputs:
    """A finished run's diagnostics and steam snapshots, read into memory (the files are closed)."""

    def __init__(self, run_dir: str | Path, what: str = "run"):
        import xarray as xr

        self.dir = Path(run_dir)
        for name in (DIAGNOSTICS, FIELDS):
            if not (self.dir / name).is_file():
                raise FileNotFoundError(f"the {what} directory {self.dir} has no {name}")
        with xr.open_dataset(self.dir / DIAGNOSTICS) as d:
            self.time = np.asarray(d["time"].values, dtype=np.float64)
            self.series = {k: np.asarray(d[k].values, dtype=np.float64) for k in d.data_vars if d[k].dims == ("time",)}
        with xr.open_dataset(self.dir / FIELDS) as f:
            if "steam" not in f:
                raise ValueError(f"{self.dir / FIELDS} holds no steam variable")
            self.snap_time = np.asarray(f["time"].values, dtype=np.float64)
            self.snap_step = np.asarray(f["step"].values, dtype=np.int64)
            self.z = np.asarray(f["z_c"].values, dtype=np.float64)
            self.profile = np.asarray(f["steam"].mean(dim=("y_c", "x_c")).values, dtype=np.float64)  # (time, z)
            self.last_column = self.profile[-1] if len(self.profile) else np.zeros_like(self.z)
        if len(self.time) == 0:
            raise ValueError(f"the {what} {self.dir} made no step")

    def diagnostic(self, name: str) -> np.ndarray:
        if name not in self.series:
            raise KeyError(f"{self.dir / DIAGNOSTICS} has no diagnostic {name!r}")
        return self.series[name]


def onset_time(time: np.ndarray, mass: np.ndarray, threshold: float) -> float:
    """The first time at which ``mass`` reaches ``threshold`` (linear between records); the
    last time if it never does (a run whose steam never sets in scores as setting in at its end)."""
    above = np.flatnonzero(mass >= threshold)
    if len(above) == 0:
        return float(time[-1])
    i = int(above[0])
    if i == 0:
        return float(time[0])
    m0, m1 = mass[i - 1], mass[i]
    return float(time[i - 1] + (time[i] - time[i - 1]) * (threshold - m0) / (m1 - m0))


def plume_height(z: np.ndarray, column: np.ndarray, fraction: float) -> float:
    """The height below which ``fraction`` of the steam in the layer means ``column`` lies
    (linear within a layer, layers of equal thickness centred on ``z``); 0 without steam."""
    total = float(column.sum())
    if not total > 0.0:
        return 0.0
    dz = float(z[1] - z[0]) if len(z) > 1 else 1.0
    cum = np.concatenate(([0.0], np.cumsum(column))) / total  # at the layers' lower faces
    faces = np.concatenate(([z[0] - 0.5 * dz], z + 0.5 * dz))
    k = int(np.searchsorted(cum, fraction, side="left"))
    k = min(max(k, 1), len(column))
    c0, c1 = cum[k - 1], cum[k]
    return float(faces[k - 1] + dz * ((fraction - c0) / (c1 - c0) if c1 > c0 else 0.0))


def relative_rms(value: np.ndarray, target: np.ndarray) -> float:
    """||value - target|| / ||target|| (root mean squares); ||value - target|| / 1 when the target is 0."""
    scale = math.sqrt(float(np.mean(np.square(target))))
    err = math.sqrt(float(np.mean(np.square(value - target))))
    return err / scale if scale > 0.0 else err


def matching(times: np.ndarray, wanted: np.ndarray, tol: float) -> np.ndarray:
    """The index in ``times`` of each of ``wanted`` (within ``tol``), -1 where none matches."""
    idx = np.searchsorted(times, wanted)
    out = np.full(len(wanted), -1, dtype=np.int64)
    for n, (i, t) in enumerate(zip(idx, wanted)):
        for c in (i - 1, i):
            if 0 <= c < len(times) and abs(times[c] - t) <= tol:
                out[n] = c
    return out


def snapshot_steps(steps: int, every: int) -> list[int]:
    """The steps whose fields a run of ``steps`` steps saves with ``output.fields_every`` = every:
    the start (0), every ``every`` steps, and the end."""
    saved = {0, steps}
    if every > 0:
        saved.update(range(every, steps + 1, every))
    return sorted(saved)
