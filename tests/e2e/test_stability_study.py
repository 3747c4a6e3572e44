"""The stability study (experiments/stability.yaml) end to end on a few of its cases, and its
collector's classification of outcomes on job directories made by hand."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml

from steamlab.studies.collect import collect as collect_sweep
from steamlab.studies.collect import read_job
from steamlab.studies.stability import case_row

ENV = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")
CASES = "zero_sources,stiff_drag_explicit,explicit_diffusion_refused,particle_cap"


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    d = tmp_path_factory.mktemp("stability")
    sweep = d / "sweep"
    exe = [sys.executable, "-c", "from steamlab.cli.run import main; main()"]
    r = subprocess.run(
        exe
        + [
            "-m",
            "+experiment=stability",
            "grid.shape=[10,8,12]",
            "run.steps=30",
            f"+case={CASES}",
            f"hydra.sweep.dir={sweep}",
        ],
        cwd=d,
        capture_output=True,
        text=True,
        env=ENV,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    table, ds = collect_sweep(sweep)
    return sweep, table, ds


def test_each_case_has_its_expected_outcome(study):
    sweep, table, _ = study
    rows = table.set_index("case")
    assert sorted(rows.index) == sorted(CASES.split(","))
    assert rows.loc["zero_sources", "outcome"] == "bounded"
    assert rows.loc["zero_sources", "max_speed"] == 0.0 and rows.loc["zero_sources", "droplets"] == 0
    assert rows.loc["particle_cap", "outcome"] == "bounded"
    assert rows.loc["particle_cap", "droplets"] <= 200
    assert rows.loc["particle_cap", "budget_error"] < 1e-12
    for case, needle in (("stiff_drag_explicit", "drag.max_kdt"), ("explicit_diffusion_refused", "diffusion.substep")):
        assert rows.loc[case, "outcome"] == "refused"
        assert needle in rows.loc[case, "message"]
        assert rows.loc[case, "steps_run"] == 0
    assert rows["passed"].all()
    text = (sweep / "report.md").read_text()
    assert "4 of 4 cases have their expected outcome" in text
    assert "`+case=particle_cap`" in text
    csv = pd.read_csv(sweep / "summary.csv")
    for col in ("case", "outcome", "passed", "steps_run", "max_speed", "max_cfl", "budget_error", "message"):
        assert col in csv.columns, col


def _job(tmp_path, name, status, steps_done, cfl, expect="bounded", budget=1e-14, max_cfl=50.0):
    """A job directory as a run leaves it: .hydra/config.yaml, result.json, diagnostics.nc."""
    p = tmp_path / name
    (p / ".hydra").mkdir(parents=True)
    (p / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump([f"+case={name}"]))
    (p / ".hydra" / "config.yaml").write_text(
        yaml.safe_dump(
            {"run": {"steps": 10, "max_cfl": max_cfl}, "case": {"name": name, "expect": expect, "budget_tol": 1e-8}}
        )
    )
    (p / "result.json").write_text(
        json.dumps(
            {
                "status": status,
                "steps_completed": steps_done,
                "error": "" if status == "completed" else "SimulationError: boom",
            }
        )
    )
    if steps_done:
        n = steps_done
        xr.Dataset(
            {
                "max_speed": ("time", np.linspace(1, 2, n)),
                "cfl": ("time", np.full(n, cfl)),
                "steam_mass": ("time", np.ones(n)),
                "vapor_mass": ("time", np.ones(n)),
                "kinetic_energy": ("time", np.ones(n)),
                "water_budget_error": ("time", np.full(n, budget)),
                "particle_count": ("time", np.arange(n)),
            }
        ).to_netcdf(p / "diagnostics.nc")
    return read_job(tmp_path, p)


def test_outcomes_are_classified(tmp_path):
    assert case_row(_job(tmp_path, "ok", "completed", 10, 0.5))["passed"]
    row = case_row(_job(tmp_path, "leaky", "completed", 10, 0.5, budget=1e-3))
    assert row["outcome"] == "bounded" and not row["passed"]  # a budget that does not close fails the case
    row = case_row(_job(tmp_path, "stopped", "failed", 4, 60.0))
    assert row["outcome"] == "stopped" and not row["passed"] and "boom" in row["message"]
    row = case_row(_job(tmp_path, "refused", "failed", 0, 0.0, expect="refused"))
    assert row["outcome"] == "refused" and row["passed"]
    row = case_row(_job(tmp_path, "fast", "completed", 10, 80.0))
    assert row["outcome"] == "unbounded" and not row["passed"]
    assert case_row(_job(tmp_path, "growth", "completed", 10, 0.5))["speed_growth"] == pytest.approx(2.0 / (1 + 4 / 9))
