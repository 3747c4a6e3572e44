"""Random overrides on the command line never give a traceback or a corrupt file.

Each example is one ``steamlab`` process on a small grid for a couple of steps, with one to
three overrides drawn from real keys and hostile values (wrong types, negatives, zeros,
huge numbers, NaN, lists, unknown keys and plugins).  Whatever is drawn, the process must
end with status 0 (a run) or a user-error status, no Python traceback, and, if it wrote
``diagnostics.nc``, a file that opens.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
import xarray as xr

hyp = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

ENV = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")
KEYS = [
    "run.dt",
    "run.steps",
    "grid.h",
    "grid.shape",
    "grid.sides",
    "grid.top",
    "scene.rho",
    "scene.C_D",
    "scene.beta",
    "scene.alpha",
    "scene.T_a",
    "scene.epsilon",
    "scene.nu",
    "scene.particle_mass",
    "scene.max_particles",
    "advection",
    "advection.cfl",
    "pressure",
    "pressure.tol",
    "diffusion",
    "noise",
    "drag",
    "seed",
    "output.fields_every",
    "output.checkpoint_every",
    "run.precision",
    "run.check_every",
    "run.max_cfl",
    "scene.D_t",
    "scene.k_b",
    "diffusion.substep",
    "scene.saturation",
    "scene.units",
    "scene.extinction",
    "render.extinction",
    "scene",
    "nokey",
    "scene.nokey",
    "scene.breeze.velocity",
    "scene.breeze.width",
    "scene.water",
]
VALUES = st.one_of(
    st.sampled_from(
        [
            "-1",
            "0",
            "1e308",
            "nan",
            "inf",
            "-0.5",
            "abc",
            "[1,2]",
            "[4,4,4]",
            "[3,2,0]",
            "null",
            "true",
            "periodic",
            "open",
            "wall",
            "float32",
            "mgpcg",
            "muscl",
            "none",
            "fig3_3",
            "''",
            "buck",
            "SI",
            "physical",
            "teacup",
            "onsen",
            "masked_iccg",
            "[1,0,0]",
        ]
    ),
    st.integers(-5, 40).map(str),
    st.floats(-10, 10, allow_nan=False).map(lambda x: f"{x:.3g}"),
)


@settings(
    max_examples=int(os.environ.get("STEAMLAB_FUZZ_EXAMPLES", "24")),
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(st.lists(st.tuples(st.sampled_from(KEYS), VALUES), min_size=1, max_size=3))
def test_random_overrides_never_traceback(tmp_path, pairs):
    out = tmp_path / f"run{abs(hash(tuple(pairs)))}"
    base = ["grid.shape=[6,5,7]", "run.steps=2", "render=none", "run.progress=false", "output.fields_every=1"]
    args = base + [f"{k}={v}" for k, v in pairs] + [f"output.dir={out}"]
    exe = [sys.executable, "-c", "from steamlab.cli.run import main; main()"]
    r = subprocess.run(exe + args, cwd=tmp_path, capture_output=True, text=True, env=ENV, timeout=600)
    text = r.stdout + r.stderr
    assert "Traceback" not in text, (args, text[-3000:])
    assert r.returncode in (0, 1, 2, 3), (args, r.returncode, text[-2000:])
    if r.returncode != 0:
        assert text.strip(), args  # a failure always says something
    diag = out / "diagnostics.nc"
    if diag.exists():
        with xr.open_dataset(diag) as ds:
            assert ds.sizes["time"] >= 0
