"""The NaN/Inf and blow-up guard and mid-run refusals, on the command line: the run stops at the
first bad step with one message naming the field, the step, the cell and the likely cause
(exit 3), result.json says failed with that message, and every file written so far opens."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import netCDF4
import numpy as np
import xarray as xr

ENV = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")
SMALL = ["grid.shape=[14,12,16]", "render=none", "run.progress=false"]


def steamlab(*args, cwd):
    exe = [sys.executable, "-c", "from steamlab.cli.run import main; main()"]
    return subprocess.run(exe + SMALL + list(args), cwd=cwd, capture_output=True, text=True, env=ENV, timeout=900)


def _failed(out, r):
    assert r.returncode == 3, (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr + r.stdout
    res = json.loads((out / "result.json").read_text())
    assert res["status"] == "failed"
    msg = r.stderr.strip().splitlines()[-1]
    assert res["error"].split(": ", 1)[1] in msg  # the same message in result.json as on the terminal
    return res, msg


def test_non_finite_velocity_names_field_step_cell_and_cause(tmp_path):
    """k_b = 1e200 overflows the buoyancy in the first step."""
    out = tmp_path / "o"
    r = steamlab("run.steps=20", "scene.k_b=1e200", f"output.dir={out}", cwd=tmp_path)
    res, msg = _failed(out, r)
    assert "at step 1" in msg and "non-finite u at cell (k=" in msg, msg
    assert "scene.k_b" in msg  # the likely cause
    assert res["steps_completed"] == 0
    netCDF4.Dataset(out / "diagnostics.nc").close()  # written header, no steps: still a valid file


def test_blow_up_stops_at_max_cfl_and_keeps_every_step_written(tmp_path):
    """k_b = 3000 with semi-Lagrangian advection: the plume accelerates past CFL 50 within a few
    steps; the guard stops the run there and diagnostics.nc and fields.nc hold every step up to it."""
    out = tmp_path / "o"
    r = steamlab(
        "run.steps=200",
        "scene.k_b=3000",
        "advection=semi_lagrangian",
        "pressure=mgpcg",
        "output.fields_every=2",
        f"output.dir={out}",
        cwd=tmp_path,
    )
    res, msg = _failed(out, r)
    assert "blew up at step" in msg and "run.max_cfl=50" in msg and "scene.k_b" in msg, msg
    n = res["steps_completed"]
    assert 1 <= n < 200 and f"at step {n} " in msg
    with xr.open_dataset(out / "diagnostics.nc") as ds:
        assert list(ds.step.values) == list(range(1, n + 1))
        assert ds.cfl.values[-1] > 50 and (ds.cfl.values[:-1] <= 50).all()
    with xr.open_dataset(out / "fields.nc") as f:
        assert f.sizes["time"] >= 1 and np.isfinite(f["temperature"].values).all()
    # the same case with the guard off runs to the end: the guard, not the numerics, stopped it
    r2 = steamlab(
        "run.steps=20",
        "scene.k_b=3000",
        "advection=semi_lagrangian",
        "pressure=mgpcg",
        "run.max_cfl=0",
        "output.fields_every=0",
        f"output.dir={tmp_path / 'off'}",
        cwd=tmp_path,
    )
    assert r2.returncode == 0, r2.stderr[-2000:]


def test_a_bound_crossed_mid_run_stops_cleanly(tmp_path):
    """muscl limited to 2 sub-steps at dt = 0.5: once the plume's CFL passes 1 the scheme refuses
    the step; the run stops there (no traceback) and keeps the steps before it."""
    out = tmp_path / "o"
    r = steamlab(
        "run.steps=200",
        "run.dt=0.5",
        "advection.max_substeps=2",
        "diffusion=implicit",
        f"output.dir={out}",
        cwd=tmp_path,
    )
    res, msg = _failed(out, r)
    assert "run stopped at step" in msg and "advection.max_substeps=2" in msg and "run.dt" in msg, msg
    n = res["steps_completed"]
    assert n >= 1 and f"at step {n + 1} " in msg
    with xr.open_dataset(out / "diagnostics.nc") as ds:
        assert list(ds.step.values) == list(range(1, n + 1))


def test_explicit_diffusion_past_its_limit_is_refused_before_any_work(tmp_path):
    """D_t dt / h^2 = 3 (18 x the 1/6 limit) with sub-stepping off: refused when the run is built,
    naming dt, the limit and the switch, with nothing written."""
    out = tmp_path / "o"
    r = steamlab("run.steps=5", "scene.D_t=30", "diffusion.substep=false", f"output.dir={out}", cwd=tmp_path)
    assert r.returncode == 2, r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    for needle in ("dt=0.1", "D_max=30", "diffusion.substep=true", "scene.D_t"):
        assert needle in r.stderr, (needle, r.stderr)
    assert not (out / "diagnostics.nc").exists()
