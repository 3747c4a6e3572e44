"""steamlab-export RUN_DIR --vdb: one OpenVDB file per saved frame, read back by an independent
reader (tinyvdb, and libopenvdb's own Python module where Debian's python3-openvdb is installed)
and compared with fields.nc."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

tinyvdb = pytest.importorskip("tinyvdb")
if importlib.util.find_spec("xuvdb") is None:  # looked up, not imported: importing it slows numba here
    pytest.skip("the VDB writer xuvdb (extra 'vdb') is not installed", allow_module_level=True)

ENV = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")
GRIDS = {"density": "steam", "temperature": "temperature", "vapor": "vapor"}


def _cli(module_main, *args, cwd=None):
    module = {"main": "run", "export_main": "export"}[module_main]
    exe = [sys.executable, "-c", f"from steamlab.cli.{module} import {module_main}; {module_main}()"]
    return subprocess.run(exe + list(args), capture_output=True, text=True, env=ENV, timeout=900, cwd=cwd)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """The default scene and grid (fig3_1, 32^3), 60 steps, frames at steps 0, 30 and 60."""
    d = tmp_path_factory.mktemp("vdb")
    run = d / "run"
    r = _cli(
        "main",
        "run.steps=60",
        "output.fields_every=30",
        "render=none",
        "run.progress=false",
        f"output.dir={run}",
        cwd=d,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    r = _cli("export_main", str(run), "--vdb")
    assert r.returncode == 0, r.stderr[-3000:]
    return run


def _read_tinyvdb(path: Path, shape_xyz):
    out = {}
    with tinyvdb.open(str(path)) as f:
        f.read_grids()
        for i in range(f.grid_count):
            g = f.grid(i)
            dense = g.materialize_dense((0, 0, 0), shape_xyz)
            nx, ny, nz = shape_xyz
            a = np.frombuffer(dense.to_bytes(), np.float32).reshape(nz, ny, nx)  # x fastest: (z, y, x)
            out[g.name] = (a, g.transform, g.metadata, g.type_name)
    return out


def test_one_file_per_frame_equal_to_the_netcdf_fields(exported):
    files = sorted((exported / "vdb").glob("*.vdb"))
    assert [p.name for p in files] == ["steam_0001.vdb", "steam_0002.vdb", "steam_0003.vdb"]
    frames = json.loads((exported / "vdb" / "frames.json").read_text())["frames"]
    assert [(f["file"], f["step"]) for f in frames] == [(p.name, s) for p, s in zip(files, (0, 30, 60))]
    with xr.open_dataset(exported / "fields.nc") as ds:
        nz, ny, nx = ds["steam"].shape[1:]
        assert float(ds["steam"].isel(time=-1).max()) > 0  # there is steam to compare
        for it, path in enumerate(files):
            grids = _read_tinyvdb(path, (nx, ny, nz))
            assert sorted(grids) == sorted(GRIDS)
            for name, var in GRIDS.items():
                a, tr, meta, tname = grids[name]
                ref = ds[var].isel(time=it).values.astype(np.float32)
                np.testing.assert_array_equal(a, ref, err_msg=f"{path.name}:{name}")
                assert tname == "Tree_float_5_4_3" and meta["class"] == "fog volume"
                assert meta["steamlab_step"] == frames[it]["step"] and meta["steamlab_variable"] == var
                assert tr["voxel_size"] == (1.0, 1.0, 1.0)
                assert tr["translation"] == (0.5, 0.5, 0.5)  # the first cell centre: index = world - h/2
    # the steam grid is sparse: only voxels with steam are active
    with tinyvdb.open(str(files[-1])) as f:
        f.read_grids()
        counts = {f.grid(i).name: f.grid(i).active_voxel_count() for i in range(f.grid_count)}
    assert 0 < counts["density"] < nx * ny * nz and counts["temperature"] == nx * ny * nz


PYOPENVDB = (
    shutil.which("python3")
    and subprocess.run(["/usr/bin/python3", "-c", "import pyopenvdb"], capture_output=True).returncode == 0
    if Path("/usr/bin/python3").exists()
    else False
)


@pytest.mark.skipif(not PYOPENVDB, reason="Debian's python3-openvdb (libopenvdb) is not installed")
def test_libopenvdb_reads_the_files(exported):
    """OpenVDB's own reader (Debian's python3-openvdb, under the system Python) agrees."""
    path = sorted((exported / "vdb").glob("*.vdb"))[-1]
    code = f"""
import json, numpy as np, pyopenvdb as vdb
grids, meta = vdb.readAll({str(path)!r})
out = {{}}
for g in grids:
    a = np.zeros((32, 32, 32), np.float32)
    g.copyToArray(a, ijk=(0, 0, 0))
    out[g.name] = [float(a.sum()), str(g.gridClass), g.transform.voxelSize()[0], float(a[15, 16, 3])]
print(json.dumps(out))
"""
    r = subprocess.run(["/usr/bin/python3", "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    with xr.open_dataset(exported / "fields.nc") as ds:
        for name, var in GRIDS.items():
            ref = ds[var].isel(time=-1).values.astype(np.float32).transpose(2, 1, 0)  # (x, y, z)
            assert got[name][0] == pytest.approx(float(ref.sum(dtype=np.float32)), rel=1e-5)
            assert got[name][1].upper().startswith("FOG")
            assert got[name][2] == 1.0
            assert got[name][3] == float(ref[15, 16, 3])


def test_bad_input_names_what_is_wrong(tmp_path, exported):
    r = _cli("export_main", str(tmp_path / "nothing"), "--vdb")
    assert r.returncode == 2 and "fields.nc" in r.stderr and "Traceback" not in r.stderr
    r = _cli("export_main", str(exported), "--vdb", "--grids", "density,smoke", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "smoke" in r.stderr and "density, temperature, vapor" in r.stderr
    assert not (tmp_path / "o").exists()
    r = _cli("export_main", str(exported))
    assert r.returncode == 2 and "--vdb" in r.stderr


def test_python_api_and_a_grid_subset(tmp_path, exported):
    """From Python the writing runs in a child process: this one's numba keeps its speed."""
    import sys

    from steamlab.records.vdb import export_vdb

    paths = export_vdb(exported / "fields.nc", tmp_path / "only", grids=("density",))
    assert len(paths) == 3
    assert "xuvdb" not in sys.modules and "quadrants" not in sys.modules
    with tinyvdb.open(str(paths[0])) as f:
        f.read_grids()
        assert f.grid_count == 1 and f.grid(0).name == "density"


def test_a_run_with_solids_exports_its_solid_grid(tmp_path):
    """A teacup run keeps its solid mask in fields.nc (static ``solid``), and every VDB file carries
    it as the ``solid`` grid beside the fields, so Blender's sequence import brings the cup."""
    from steamlab.api import compose
    from steamlab.core.grid import MacGrid
    from steamlab.physics.solids import build_solids

    run = tmp_path / "cup"
    over = [
        "scene=teacup",
        "grid.shape=[16,16,16]",
        "run.steps=10",
        "output.fields_every=5",
        "render=none",
        "run.progress=false",
        f"output.dir={run}",
    ]
    r = _cli("main", *over, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    cfg = compose(over)
    mask = build_solids(cfg.scene, MacGrid.from_shape(cfg.grid.shape, cfg.grid.h, cfg.grid.sides)).cell
    with xr.open_dataset(run / "fields.nc") as ds:
        np.testing.assert_array_equal(ds["solid"].values, mask)
    r = _cli("export_main", str(run), "--vdb")
    assert r.returncode == 0, r.stderr[-3000:]
    files = sorted((run / "vdb").glob("*.vdb"))
    assert len(files) == 3
    for path in files:
        grids = _read_tinyvdb(path, (16, 16, 16))
        assert sorted(grids) == sorted([*GRIDS, "solid"])
        np.testing.assert_array_equal(grids["solid"][0], mask.astype(np.float32))
