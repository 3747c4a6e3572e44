"""Sweeps as a user runs them: a joblib multirun with a failing job and its collection, a
study from experiments/, and bitwise reproducibility across worker processes."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from steamlab.studies.collect import collect as collect_sweep

TINY = ["grid.shape=[10,8,12]", "run.steps=20", "run.progress=false", "output.fields_every=10"]

# A Hydra callback that runs in the job's own process (a joblib worker) and records
# the numba thread count the job ran with.
PROBE = """
import json, os
from pathlib import Path
from hydra.experimental.callback import Callback


class ThreadProbe(Callback):
    def on_job_end(self, config, job_return, **kwargs):
        import numba
        from hydra.core.hydra_config import HydraConfig

        out = Path(HydraConfig.get().runtime.output_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "threads.json").write_text(json.dumps({"threads": numba.get_num_threads(), "pid": os.getpid()}))
"""


def _env(pythonpath=None):
    env = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")
    env.pop("NUMBA_NUM_THREADS", None)  # let the launcher choose
    if pythonpath:
        env["PYTHONPATH"] = os.pathsep.join([str(pythonpath)] + [p for p in [env.get("PYTHONPATH")] if p])
    return env


def steamlab(*args, cwd, pythonpath=None):
    exe = [sys.executable, "-c", "from steamlab.cli.run import main; main()"]
    return subprocess.run(exe + list(args), cwd=cwd, capture_output=True, text=True, env=_env(pythonpath), timeout=900)


def collect_cli(sweep_dir, cwd):
    exe = [sys.executable, "-c", "import sys; from steamlab.cli.collect import main; sys.exit(main())", str(sweep_dir)]
    return subprocess.run(exe, cwd=cwd, capture_output=True, text=True, env=_env(), timeout=300)


def load(path):
    with xr.open_dataset(path) as ds:
        return ds.load()


@pytest.fixture(scope="module")
def failing_sweep(tmp_path_factory):
    """Four jobs under joblib (two workers); run.dt=-1 is a config error, recorded as failed."""
    d = tmp_path_factory.mktemp("sweep")
    (d / "steamlab_probe.py").write_text(PROBE)
    sweep = d / "multirun"
    r = steamlab(
        "-m",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        *TINY,
        "run.dt=0.1,0.05,0.025,-1",
        f"hydra.sweep.dir={sweep}",
        "+hydra.callbacks.threads._target_=steamlab_probe.ThreadProbe",
        cwd=d,
        pythonpath=d,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return sweep


def test_a_failing_job_does_not_stop_the_sweep(failing_sweep):
    results = {p.parent.name: json.loads(p.read_text()) for p in failing_sweep.glob("*/result.json")}
    assert sorted(results) == ["0", "1", "2", "3"]
    assert [results[k]["status"] for k in "012"] == ["completed"] * 3
    assert all(results[k]["steps_completed"] == 20 for k in "012")
    assert results["3"]["status"] == "failed" and "run.dt" in results["3"]["error"]
    assert not (failing_sweep / "3" / "diagnostics.nc").exists()


def test_joblib_workers_cap_numba_threads(failing_sweep):
    from joblib import cpu_count

    probes = [json.loads(p.read_text()) for p in failing_sweep.glob("*/threads.json")]
    assert len(probes) == 4
    assert all(p["pid"] != os.getpid() for p in probes)
    # loky gives each of its n_jobs workers NUMBA_NUM_THREADS = cpu_count // n_jobs
    assert {p["threads"] for p in probes} == {max(cpu_count() // 2, 1)}


def test_collect_writes_summary_and_sweep_nc(failing_sweep, tmp_path):
    r = collect_cli(failing_sweep, tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "4 jobs" in r.stdout and "1 failed" in r.stdout and "run.dt" in r.stdout

    table = pd.read_csv(failing_sweep / "summary.csv")
    assert len(table) == 4
    for col in (
        "job",
        "grid.shape",
        "run.steps",
        "run.progress",
        "run.dt",
        "status",
        "error",
        "steps_completed",
        "max_speed",
        "steam_mass",
        "plume_asymmetry",
        "circulation_index",
        "nusselt",
        "seconds_total",
        "steps_per_second",
        "median_seconds_step",
    ):
        assert col in table.columns, col
    table = table.set_index("job")
    assert list(table["status"]) == ["completed"] * 3 + ["failed"]
    assert "run.dt" in table.loc[3, "error"] and table.loc[3, "steps_completed"] == 0
    assert list(table["steps_completed"][:3]) == [20] * 3 and list(table["steps_requested"]) == [20] * 4
    assert list(table["run.dt"]) == [0.1, 0.05, 0.025, -1.0]
    assert table["max_speed"][:3].notna().all() and np.isnan(table.loc[3, "max_speed"])

    ds = xr.open_dataset(failing_sweep / "sweep.nc")
    assert list(ds["run"].values) == ["0", "1", "2"]
    assert ds.sizes["step"] == 20 and list(ds["step"].values) == list(range(1, 21))
    assert ds["steam_mass"].dims == ("run", "step") and ds["steam_mass"].attrs["units"]
    np.testing.assert_allclose(ds["run_dt"].values, [0.1, 0.05, 0.025])
    assert ds["run_dt"].attrs["override_key"] == "run.dt"
    assert "run_dt" in ds.coords and "grid_shape" in ds.coords and "status" in ds.coords
    assert list(ds["status"].values) == ["completed"] * 3
    # runs of different dt line up by step; the model time is per run
    np.testing.assert_allclose(ds["time"].isel(step=-1).values, 20 * ds["run_dt"].values)
    for run in ds["run"].values:
        one = load(failing_sweep / run / "diagnostics.nc")
        np.testing.assert_array_equal(ds["vapor_mass"].sel(run=run).values, one["vapor_mass"].values)
    for value in ds.attrs.values():
        assert isinstance(value, (str, int, float, np.integer, np.floating)), value
    ds.close()


def test_collect_marks_crashed_and_missing_jobs_and_pads(failing_sweep, tmp_path):
    sweep = tmp_path / "partial"
    shutil.copytree(failing_sweep / "0", sweep / "0")
    shutil.copytree(failing_sweep / "1", sweep / "1")
    (sweep / "1" / "result.json").unlink()  # as if killed after 7 steps
    short = load(sweep / "1" / "diagnostics.nc").isel(time=slice(0, 7))
    (sweep / "1" / "diagnostics.nc").unlink()
    short.to_netcdf(sweep / "1" / "diagnostics.nc")
    shutil.copytree(failing_sweep / "2" / ".hydra", sweep / "10" / ".hydra")  # never started

    table, ds = collect_sweep(sweep)
    assert list(table["job"]) == ["0", "1", "10"]
    assert list(table["status"]) == ["completed", "crashed", "missing"]
    assert list(table["steps_completed"][:2]) == [20, 7]
    back = xr.open_dataset(sweep / "sweep.nc")
    assert list(back["run"].values) == ["0", "1"] and back.sizes["step"] == 20
    assert list(back["status"].values) == ["completed", "crashed"]
    vapor = back["vapor_mass"].sel(run="1").values
    assert np.isfinite(vapor[:7]).all() and np.isnan(vapor[7:]).all()
    back.close()


def test_collect_without_jobs_exits_2(tmp_path):
    (tmp_path / "empty").mkdir()
    for target in (tmp_path / "empty", tmp_path / "nowhere"):
        r = collect_cli(target, tmp_path)
        assert r.returncode == 2
        assert str(target) in r.stderr and "Traceback" not in r.stderr


def test_experiment_runs_as_a_study(tmp_path):
    sweep = tmp_path / "smoke"
    r = steamlab("-m", "+experiment=smoke_sweep", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    table, ds = collect_sweep(sweep)
    assert len(table) == 4 and set(table["status"]) == {"completed"}
    assert set(table["experiment"]) == {"smoke_sweep"}
    assert sorted(zip(table["scene.rho"], table["seed"])) == [(1.0, 0), (1.0, 1), (5.0, 0), (5.0, 1)]
    assert set(table["steps_completed"]) == {20}
    diag = load(sweep / "0" / "diagnostics.nc")
    assert json.loads(diag.attrs["choices_json"])["experiment"] == "smoke_sweep"  # the study was loaded
    assert load(sweep / "0" / "fields.nc").sizes["x_c"] == 10
    # the study's pass rule: rho damps the flow, for every seed
    speed = table.set_index(["seed", "scene.rho"])["max_speed"]
    for seed in (0, 1):
        assert speed[(seed, 5.0)] < speed[(seed, 1.0)]
    assert ds["scene_rho"].attrs["override_key"] == "scene.rho"


@pytest.mark.parametrize("multirun", [True, False])
def test_unknown_experiment_fails_naming_it(tmp_path, multirun):
    args = (["-m"] if multirun else []) + [
        "+experiment=does_not_exist",
        *TINY,
        f"hydra.sweep.dir={tmp_path / 's'}",
        f"hydra.run.dir={tmp_path / 'r'}",
    ]
    r = steamlab(*args, cwd=tmp_path)
    assert r.returncode != 0
    text = r.stderr + r.stdout
    assert "experiment/does_not_exist" in text, text[-2000:]
    assert "smoke_sweep" in text  # Hydra lists the studies there are
    assert not list(tmp_path.rglob("diagnostics.nc"))


def test_same_seed_is_bitwise_reproducible_under_joblib(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    r = steamlab(
        "-m",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        *TINY,
        "seed=0,0,1",
        f"hydra.sweep.dir={a}",
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    # one worker in the launcher's own process: the job runs on every core, not one
    r = steamlab(
        "-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=1", *TINY, "seed=0", f"hydra.sweep.dir={b}", cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr[-3000:]
    ref = load(a / "0" / "diagnostics.nc")
    names = [v for v in ref.variables if not v.startswith("seconds_")]
    assert "vapor_mass" in names and "steam_mass" in names
    for other in (a / "1", b / "0"):
        diag = load(other / "diagnostics.nc")
        for v in names:
            np.testing.assert_array_equal(diag[v].values, ref[v].values, err_msg=f"{other}: {v}")
        f_ref, f_other = load(a / "0" / "fields.nc"), load(other / "fields.nc")
        assert set(f_ref.variables) == set(f_other.variables)
        for v in f_ref.variables:
            np.testing.assert_array_equal(f_other[v].values, f_ref[v].values, err_msg=f"{other}: fields {v}")
    seed1 = load(a / "2" / "diagnostics.nc")
    assert not np.array_equal(seed1["vapor_mass"].values, ref["vapor_mass"].values)
    assert not np.array_equal(load(a / "2" / "fields.nc")["vapor"].values, load(a / "0" / "fields.nc")["vapor"].values)
