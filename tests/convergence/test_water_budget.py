"""The water budget of whole runs (diagnostics.nc's water_budget_error): all vapour, the surface
layer included, plus the droplets, against what the surface gave (counted at its reset) and what
left (counted exactly for a flux-form scheme).  Phase change, droplet motion, diffusion and
``muscl`` keep water, so the budget closes to round-off even with vapour and droplets leaving
through the open top; the semi-Lagrangian family's mass error shows in it, not hidden."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from steamlab.core.loop import run_simulation

BASE = ["grid.shape=[16,12,14]", "run.steps=300", "run.progress=false", "render=none", "output.fields_every=0"]


def _diag(compose, tmp_path, *extra):
    cfg = compose(BASE + list(extra))
    run_simulation(cfg, tmp_path)
    with xr.open_dataset(tmp_path / "diagnostics.nc") as ds:
        return ds.load()


ROUND_OFF = 1e-12
SOLVER = 1e-8  # implicit diffusion keeps water to its CG tolerance (1e-10 per solve): 2e-9 measured


@pytest.mark.parametrize(
    "extra, tol",
    [
        ((), ROUND_OFF),
        (("scene=fig3_3",), ROUND_OFF),
        (("grid.sides=open",), ROUND_OFF),
        (("grid.sides=periodic", "pressure=mgpcg"), ROUND_OFF),
        (("diffusion=implicit",), SOLVER),
        (("grid.sides=open", "diffusion=implicit"), SOLVER),
    ],
)
def test_budget_closes_with_outflow(compose, tmp_path, extra, tol):
    ds = _diag(compose, tmp_path, *extra)
    err = np.abs(ds["water_budget_error"].values)
    assert err.max() < tol, err.max()
    # not a closed box in disguise: water left (vapour through the top, droplets), and condensed
    assert ds["water_outflow"].values[-1] > 0.02 * ds["water_emitted"].values[-1]
    assert ds["particle_count"].values.max() > 0


def test_semi_lagrangian_mass_error_shows(compose, tmp_path):
    """Semi-Lagrangian advection is not conservative: its budget error is far above round-off."""
    ds = _diag(compose, tmp_path, "advection=semi_lagrangian")
    assert np.abs(ds["water_budget_error"].values).max() > 1e-4
