"""The command line as a user meets it: a run writes its files; bad input fails at once, clearly."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import netCDF4
import numpy as np
import pytest
import xarray as xr

ENV = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")


def steamlab(*args, cwd):
    exe = [sys.executable, "-c", "from steamlab.cli.run import main; main()"]
    return subprocess.run(exe + list(args), cwd=cwd, capture_output=True, text=True, env=ENV, timeout=900)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    out = d / "out"
    r = steamlab(
        "grid.shape=[20,16,24]",
        "run.steps=60",
        "output.fields_every=20",
        f"output.dir={out}",
        "run.progress=false",
        cwd=d,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return out


def test_run_writes_contract_files(small_run):
    for f in ("diagnostics.nc", "fields.nc", "result.json"):
        assert (small_run / f).exists(), f
    res = json.loads((small_run / "result.json").read_text())
    assert res["status"] == "completed" and res["steps_completed"] == 60
    diag = xr.open_dataset(small_run / "diagnostics.nc")
    assert diag.sizes["time"] == 60
    for name in (
        "steam_mass",
        "vapor_mass",
        "water_emitted",
        "water_outflow",
        "water_budget_error",
        "particle_count",
        "kinetic_energy",
        "max_speed",
        "cfl",
        "divergence_max",
        "pressure_iterations",
        "pressure_residual",
        "plume_asymmetry",
        "circulation_index",
        "nusselt",
        "seconds_step",
        "seconds_deposit",
        "seconds_phase_change",
        "seconds_velocity",
        "seconds_scalars",
        "seconds_drag",
        "seconds_motion",
    ):
        assert name in diag, name
        assert diag[name].attrs.get("units") is not None and diag[name].attrs.get("long_name"), name
    fields = xr.open_dataset(small_run / "fields.nc")
    assert fields.sizes["time"] == 4  # step 0, 20, 40, 60
    assert fields["u"].dims == ("time", "z_c", "y_c", "x_f")
    assert fields["w"].dims == ("time", "z_f", "y_c", "x_c")
    assert fields.sizes["x_f"] == fields.sizes["x_c"] + 1 == 21
    assert fields["x_f"].attrs["c_grid_axis_shift"] == -0.5
    for ds in (diag, fields):
        for key in (
            "config_yaml",
            "choices_json",
            "overrides_json",
            "git_commit",
            "git_dirty",
            "steamlab_version",
            "versions_json",
            "seed",
        ):
            assert key in ds.attrs, key
        assert json.loads(ds.attrs["choices_json"])["scene"] == "fig3_1"


def test_run_makes_steam_and_stays_divergence_free(small_run):
    diag = xr.open_dataset(small_run / "diagnostics.nc")
    steam = diag["steam_mass"].values
    count = diag["particle_count"].values
    assert steam[0] >= 0 and steam[-1] > 0 and count[-1] > 0
    assert steam[-1] > steam[0]
    # pressure.tol = 1e-6 (relative residual): no cell changes its volume by more than 10 tol per step
    dt, tol = 0.1, 1e-6
    assert np.all(diag["divergence_max"].values * dt < 10 * tol)
    assert np.all(diag["pressure_residual"].values <= tol)


def test_steps_and_overrides_from_the_issue(tmp_path):
    out = tmp_path / "o"
    r = steamlab(
        "grid.shape=[48,32,40]",
        "run.steps=20",
        "scene=fig3_3",
        "noise=none",
        f"output.dir={out}",
        "run.progress=false",
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    ds = netCDF4.Dataset(out / "fields.nc")
    assert ds["temperature"].shape[1:] == (40, 32, 48)  # (z, y, x)
    ds.close()


@pytest.mark.parametrize(
    "override, needles",
    [
        ("grid.shap=[8,8,8]", ["grid.shap"]),
        ("run.steps=abc", ["run.steps", "abc"]),
        ("pressure=nope", ["pressure", "nope", "iccg"]),
        ("scene=nope", ["scene", "fig3_1"]),
        ("run.dt=-0.1", ["run.dt", "-0.1"]),
        ("scene.rho=0", ["scene.rho"]),
        ("advection.cfl=2.0", ["advection.cfl", "(0, 1]"]),
        ("run.precision=float16", ["run.precision", "float16", "float32"]),
        ("advection=-1", ["advection=-1", "plugin name", "muscl"]),
        ("scene=3", ["scene=3", "fig3_1"]),
        ("output.checkpoint_every=-2", ["output.checkpoint_every", "-2"]),
        # an impossible grid
        ("grid.shape=[0,8,8]", ["grid.shape", "[0, 8, 8]", "nx must be >= 1"]),
        ("grid.shape=[8,8]", ["grid.shape", "three cell counts"]),
        ("grid.h=0", ["grid.h", "positive"]),
        # a negative coefficient
        ("scene.D_t=-1", ["scene.D_t", "-1", ">= 0"]),
        ("scene.alpha=-2", ["scene.alpha", "-2", ">= 0"]),
        ("run.max_cfl=-1", ["run.max_cfl", "-1", ">= 0"]),
        # a plugin parameter of the wrong kind, or one the plugin does not have
        ("pressure=mgpcg pressure.max_iter=abc", ["pressure.max_iter", "abc", "Integer"]),
        ("advection.cfl=[1,2]", ["advection.cfl", "[1, 2]", "Float"]),
        ("pressure.tol=1e-3", ["pressure.tol", "FftParams"]),
        # arrays beyond the machine's memory (admission control, docs/performance.md#memory): a message, not a traceback
        ("scene.max_particles=100000000000000", ["needs about", "droplets", "scene.max_particles=100000000000000"]),
        ("scene.max_particles=100000000000", ["needs about", "available", "scene.max_particles=100000000000"]),
        ("run.memory_gb=0.5", ["needs about", "run.memory_gb=0.5", "grid.shape"]),
        ("run.memory_gb=-1", ["run.memory_gb", "-1"]),
    ],
)
def test_bad_input_fails_at_once_naming_the_key(tmp_path, override, needles):
    t0 = time.perf_counter()
    r = steamlab(*override.split(), f"output.dir={tmp_path / 'x'}", cwd=tmp_path)
    assert r.returncode != 0
    text = r.stderr + r.stdout
    for n in needles:
        assert n in text, (n, text[-2000:])
    assert "Traceback" not in text
    assert not (tmp_path / "x" / "diagnostics.nc").exists()
    assert time.perf_counter() - t0 < 120


def test_a_grid_beyond_the_memory_exits_2_at_once_naming_grid_shape_and_bytes(tmp_path):
    """512^3 needs about 37 GiB in float64: refused by the estimate within 10 s, before any array is
    allocated (a budget of 24 GiB stands for the 24 GB machine the issue names, whatever this one has)."""
    t0 = time.perf_counter()
    r = steamlab("grid.shape=[512,512,512]", "run.memory_gb=24", f"output.dir={tmp_path / 'x'}", cwd=tmp_path)
    elapsed = time.perf_counter() - t0
    text = r.stderr + r.stdout
    assert r.returncode == 2, text[-2000:]
    assert "grid.shape=[512, 512, 512]" in text and "needs about" in text and "bytes" in text
    assert "Traceback" not in text and not (tmp_path / "x" / "diagnostics.nc").exists()
    assert elapsed < 10.0, elapsed


def test_a_long_thin_grid_runs_with_the_fast_transforms(tmp_path):
    """grid.shape=[100000,2,2] used to need fft's dense 100000^2 matrix (74.5 GiB); its transforms are
    fast now, so the run is admitted and steps."""
    out = tmp_path / "o"
    r = steamlab(
        "grid.shape=[100000,2,2]", "run.steps=2", "render=none", "run.progress=false", f"output.dir={out}", cwd=tmp_path
    )
    assert r.returncode == 0, (r.stderr + r.stdout)[-3000:]
    assert (out / "diagnostics.nc").exists()


def test_unwritable_output_dir_fails_at_once_naming_the_key(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    r = steamlab("run.steps=2", f"output.dir={blocker / 'sub'}", "run.progress=false", cwd=tmp_path)
    assert r.returncode == 2
    assert "output.dir" in r.stderr and "not writable" in r.stderr and str(blocker) in r.stderr
    assert "Traceback" not in r.stderr + r.stdout


def test_a_launcher_from_an_extra_names_the_extra_when_missing(tmp_path):
    import importlib.util

    if importlib.util.find_spec("hydra_plugins.hydra_submitit_launcher") is not None:
        pytest.skip("hydra-submitit-launcher is installed here")
    r = steamlab(
        "-m", "hydra/launcher=submitit_local", "run.steps=2", f"hydra.sweep.dir={tmp_path / 'm'}", cwd=tmp_path
    )
    assert r.returncode == 2
    assert "hydra-submitit-launcher" in r.stderr and "steamlab[submitit]" in r.stderr
    assert "Traceback" not in r.stderr + r.stdout
    assert not (tmp_path / "m").exists()


def test_the_joblib_launcher_comes_with_the_base_install():
    from importlib.metadata import requires

    assert any(req.startswith("hydra-joblib-launcher") and "extra" not in req for req in requires("steamlab"))
