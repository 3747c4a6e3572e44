"""The analysis notebooks run on a collected sweep, as a user runs them after
``steamlab -m ...`` and ``steamlab-collect``: a tiny four-job multirun, collected, then
analysis/table3_1.ipynb and analysis/benard_onset.ipynb executed with nbclient in the
analysis folder with STEAMLAB_SWEEP pointing at the sweep.  Also on a subset of the runs
with NaN padding, and with an ``onset_step`` coordinate already in sweep.nc.
analysis/speed_vs_error.ipynb runs on a tiny ``+experiment=speed_vs_error`` sweep (two jobs
and the reference, collected) and a small ``steamlab-bench --speed-vs-error`` table
(STEAMLAB_ACCURACY), and on either alone.

Needs nbformat, nbclient and ipykernel (the ``test`` extra); without them the tests fail
saying so, they are not skipped."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from steamlab.studies.collect import collect

ANALYSIS = Path(__file__).resolve().parents[2] / "analysis"
NOTEBOOKS = ("table3_1.ipynb", "benard_onset.ipynb")
SWEEP = [
    "scene=fig3_1",
    "scene.rho=1.0,5.0",
    "seed=0,1",
    "grid.shape=[10,8,12]",
    "run.steps=40",
    "render=none",
    "run.progress=false",
    "output.fields_every=40",
    "hydra/launcher=basic",
]
TIMEOUT = 300  # seconds per cell


def _missing_nbtools() -> str:
    """Why the notebooks cannot be executed here ("" when they can)."""
    try:
        import ipykernel  # noqa: F401  (the python3 kernel)
        import nbclient  # noqa: F401
        import nbformat  # noqa: F401
    except ImportError as exc:
        return (
            f"the notebook tests need nbformat, nbclient and ipykernel ({exc}); install them with "
            "pip install nbformat nbclient ipykernel (they belong in the 'test' extra)"
        )
    from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel

    try:
        KernelSpecManager().get_kernel_spec("python3")
    except NoSuchKernel:
        return "no Jupyter kernel named python3: pip install ipykernel"
    return ""


def nbtools():
    """(nbformat, nbclient); a failure (not a skip) naming the packages when they are missing."""
    why = _missing_nbtools()
    if why:
        pytest.fail(why, pytrace=False)
    import nbclient
    import nbformat

    return nbformat, nbclient


def _env(**extra):
    env = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE", **extra)
    env.pop("NUMBA_NUM_THREADS", None)
    return env


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """Four jobs (rho 1 and 5, seeds 0 and 1, scene fig3_1), collected; None without the notebook
    tools (each test then fails on nbtools() before using it)."""
    if _missing_nbtools():
        return None
    d = tmp_path_factory.mktemp("nbsweep")
    out = d / "multirun"
    exe = [sys.executable, "-c", "from steamlab.cli.run import main; main()", "-m", *SWEEP, f"hydra.sweep.dir={out}"]
    r = subprocess.run(exe, cwd=d, capture_output=True, text=True, env=_env(), timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    table, ds = collect(out)
    assert len(table) == 4 and set(table["status"]) == {"completed"}, table[["job", "status", "error"]]
    assert {"scene", "scene_rho", "seed"} <= set(ds.coords) and ds.sizes["step"] == 40
    return out


def execute(name, sweep_dir, **env):
    """The notebook executed in the analysis folder on sweep_dir (in memory: the file is not rewritten)."""
    nbformat, nbclient = nbtools()
    nb = nbformat.read(ANALYSIS / name, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=TIMEOUT, kernel_name="python3", resources={"metadata": {"path": str(ANALYSIS)}}
    )
    try:
        client.execute(env=_env(STEAMLAB_SWEEP=str(sweep_dir), **env))
    except nbclient.exceptions.CellExecutionError as exc:
        pytest.fail(f"{name} failed on {sweep_dir}:\n{exc}", pytrace=False)
    return nb


def outputs(nb):
    return [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]


def pngs(nb):
    return [o for o in outputs(nb) if "image/png" in o.get("data", {})]


def text(nb):
    """Everything the notebook printed or displayed as text."""
    parts = []
    for o in outputs(nb):
        parts.append(o.get("text", ""))
        parts.append(o.get("data", {}).get("text/plain", ""))
    return "\n".join(parts)


def derived(sweep_dir, target, runs, pad_after=None, **coords):
    """A copy of the collected sweep holding only ``runs``, the (run, step) variables NaN after
    step ``pad_after`` for the last of them (as if it stopped early), plus extra run coordinates.
    An ``onset_step`` of the collection is dropped (the notebook then applies its rule)."""
    target.mkdir()
    with xr.open_dataset(sweep_dir / "sweep.nc") as full:
        ds = full.sel(run=list(runs)).drop_vars("onset_step", errors="ignore").load()
    if pad_after is not None:
        cut = (ds["run"] == runs[-1]) & (ds["step"] > pad_after)
        for name, var in ds.data_vars.items():
            if var.dims == ("run", "step"):
                ds[name] = var.astype(float).where(~cut)
    ds = ds.assign_coords({k: ("run", v) for k, v in coords.items()})
    ds.to_netcdf(target / "sweep.nc")
    table = pd.read_csv(sweep_dir / "summary.csv")
    table[table["job"].astype(str).isin(runs)].to_csv(target / "summary.csv", index=False)
    return target


def test_notebooks_are_stored_without_outputs():
    nbformat, _ = nbtools()
    for name in NOTEBOOKS:
        nb = nbformat.read(ANALYSIS / name, as_version=4)
        nbformat.validate(nb)
        code = [c for c in nb.cells if c.cell_type == "code"]
        assert code and all(not c.outputs and c.execution_count is None for c in code), name
        assert nb.cells[0].cell_type == "markdown" and "STEAMLAB_SWEEP" in nb.cells[0].source, name
        assert "steamlab-collect" in nb.cells[0].source, name


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_on_a_collected_sweep(sweep, name):
    nbtools()
    nb = execute(name, sweep)
    assert pngs(nb), f"{name} drew no figure"
    out = text(nb)
    assert str(sweep.resolve()) in out  # it read the sweep STEAMLAB_SWEEP points at
    if name == "table3_1.ipynb":
        # one group per rho within the scene, two seeds each, and the final-values table
        assert "fig3_1, scene_rho=1.0: 2 run(s)" in out and "fig3_1, scene_rho=5.0: 2 run(s)" in out
        assert "circulation_index" in out and "±" in out
    else:
        assert "scene_rho" in out and "with_onset" in out
        # steamlab-collect may add onset_step itself; then the notebook's rule must agree with it
        assert "onset_step computed" in out or "onset_step() above gives the same for 4 of 4 runs" in out, out


def test_notebooks_run_on_a_subset_with_one_seed_and_nan_padding(sweep, tmp_path):
    nbtools()
    sub = derived(sweep, tmp_path / "subset", ["0", "3"], pad_after=25)  # rho 1 seed 0, rho 5 seed 1 (stopped at 25)
    with xr.open_dataset(sub / "sweep.nc") as ds:
        assert np.isnan(ds["circulation_index"].sel(run="3", step=30)) and ds.sizes["run"] == 2
    for name in NOTEBOOKS:
        nb = execute(name, sub)
        assert pngs(nb), f"{name} drew no figure"
    one = derived(sweep, tmp_path / "one", ["2"], pad_after=10)  # one run that stopped before an onset could hold
    for name in NOTEBOOKS:
        nb = execute(name, one)
        assert pngs(nb), f"{name} drew no figure"
    out = text(nb)
    assert "onset_step computed" in out and "NaN" in out, out  # 10 steps cannot hold for 20 more


def test_benard_notebook_uses_an_onset_step_in_the_sweep(sweep, tmp_path):
    nbtools()
    given = derived(sweep, tmp_path / "given", ["0", "1", "2", "3"], onset_step=[3.0, 5.0, np.nan, 9.0])
    nb = execute("benard_onset.ipynb", given)
    assert pngs(nb)
    out = text(nb)
    assert "onset_step taken from sweep.nc" in out
    assert "4.0" in out and "9.0" in out  # rho 1: mean of 3 and 5; rho 5: the one onset


def test_onset_rule_in_the_notebook():
    """The function in benard_onset.ipynb follows the rule its markdown states."""
    nbformat, _ = nbtools()
    nb = nbformat.read(ANALYSIS / "benard_onset.ipynb", as_version=4)
    cells = [c.source for c in nb.cells if c.cell_type == "code" and "def onset_step(" in c.source]
    assert len(cells) == 1
    ns = {"np": np}
    exec(cells[0], ns)
    onset = ns["onset_step"]
    steps = np.arange(1, 41)

    def ci(*above):  # circulation index 0.2 on the given step ranges (inclusive), 0 elsewhere
        c = np.zeros(40)
        for a, b in above:
            c[a - 1 : b] = 0.2
        return c

    assert onset(steps, ci((1, 40))) == 1
    assert onset(steps, ci((5, 25))) == 5  # above at 5 and the next 20 steps
    assert np.isnan(onset(steps, ci((5, 24))))  # one step short
    assert onset(steps, ci((1, 10), (12, 40))) == 12  # a dip restarts the count
    assert np.isnan(onset(steps, np.full(40, 0.05)))  # at the threshold is not above it
    padded = ci((10, 40))
    padded[25:] = np.nan
    assert np.isnan(onset(steps, padded))  # NaN padding does not count as above
    assert np.isnan(onset(steps, np.zeros(40)))
    assert np.isnan(onset(steps[:15], ci((1, 15))[:15]))  # a run shorter than the window


# ------------------------------------------------------------------ analysis/speed_vs_error.ipynb

SVE = "speed_vs_error.ipynb"
SVE_SWEEP = [
    "+experiment=speed_vs_error",
    "grid.shape=[8,8,8]",
    "run.steps=4",
    "advection=muscl,bfecc",
    "pressure=fft",
    "hydra/launcher=basic",
]


@pytest.fixture(scope="module")
def sve_inputs(tmp_path_factory):
    """(collected speed_vs_error sweep, accuracy table .nc, the same as .csv); None without the notebook tools."""
    if _missing_nbtools():
        return None
    from steamlab.studies import speed_vs_error as accuracy

    d = tmp_path_factory.mktemp("svesweep")
    out = d / "multirun"
    exe = [
        sys.executable,
        "-c",
        "from steamlab.cli.run import main; main()",
        "-m",
        *SVE_SWEEP,
        f"hydra.sweep.dir={out}",
    ]
    r = subprocess.run(exe, cwd=d, capture_output=True, text=True, env=_env(), timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    table, _ = collect(out)
    assert list(table["role"]) == ["compared", "compared", "reference", "reference check"], table[
        ["job", "status", "role"]
    ]
    import numba

    threads = numba.get_num_threads()
    numba.set_num_threads(1)  # OpenMP threads on busy cores can take milliseconds per kernel launch
    try:
        acc = accuracy.speed_vs_error(sizes=[8], repeats=1)
    finally:
        numba.set_num_threads(threads)
    nc, csv = d / "speed_vs_error.nc", d / "speed_vs_error.csv"
    accuracy.write(acc, nc)
    accuracy.write(acc, csv)
    return out, nc, csv


def test_speed_vs_error_notebook_is_stored_without_outputs():
    nbformat, _ = nbtools()
    nb = nbformat.read(ANALYSIS / SVE, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)
    first = nb.cells[0].source
    assert nb.cells[0].cell_type == "markdown"
    for word in ("STEAMLAB_SWEEP", "STEAMLAB_ACCURACY", "steamlab-collect", "steamlab-bench --speed-vs-error"):
        assert word in first, word


def test_speed_vs_error_notebook_draws_both_parts(sve_inputs):
    nbtools()
    sweep_dir, nc, csv = sve_inputs
    for table in (nc, csv):
        nb = execute(SVE, sweep_dir, STEAMLAB_ACCURACY=str(table))
        assert len(pngs(nb)) == 2, f"{SVE} on {table}: expected two figures"
        out = text(nb)
        assert str(sweep_dir.resolve()) in out and str(table.resolve()) in out
        assert "4 jobs: 2 compared, 1 reference, 1 reference check" in out
        assert "default advection=muscl (rotating_gaussian, n=8)" in out
        assert "the default choices (muscl) are" in out


def test_speed_vs_error_notebook_with_one_input(sve_inputs, tmp_path):
    nbtools()
    sweep_dir, nc, _ = sve_inputs
    (tmp_path / "empty").mkdir()
    nb = execute(SVE, tmp_path / "empty", STEAMLAB_ACCURACY=str(nc))
    assert len(pngs(nb)) == 1 and "full-model sweep: missing" in text(nb)
    nb = execute(SVE, sweep_dir, STEAMLAB_ACCURACY=str(tmp_path / "nothing.nc"))
    assert len(pngs(nb)) == 1 and "analytic cases: missing" in text(nb)
