"""OpenVDB export of a run's saved fields (``steamlab-export RUN_DIR --vdb``).

One ``.vdb`` per saved frame of ``fields.nc``, numbered from 1 (``<prefix>_0001.vdb``, ...) so
that Blender and Houdini import the files as one animated sequence, frame n being file n;
``frames.json`` beside them gives each file's step and model time, and each grid carries them
as the (double) metadata ``steamlab_step`` and ``steamlab_time``.  Each file holds float grids
of the cell-centred fields, fog volumes with background 0:

- ``density``: the steam (droplet water per unit volume, the ``steam`` variable);
- ``temperature``, ``vapor``: the ``temperature`` and ``vapor`` variables;
- ``solid``: 1 in the cells of the solid obstacles (a cup, stones), in every file, when the
  run has them (its static ``solid`` variable), so that a sequence import brings the geometry.

Index (i, j, k) is cell (x, y, z) = (i, j, k): z is up, as in Blender.  The voxel size is the
cell size h and the translation the first cell centre, so world coordinates are the run's
coordinates (grid units, or metres in a physical scene).  Values are those of ``fields.nc`` as
float32 (rounded from a float64 file, unchanged from a float32 one).  Voxels equal to 0 are
inactive (sparse); every other voxel is active.

The files are written by ``xuvdb`` (a pure-numpy OpenVDB stream writer; the ``vdb`` extra),
each to a temporary name and then renamed.  xuvdb starts the quadrants kernel runtime.  Where
numba runs on the TBB threading layer (a system libtbb present), numba's parallel kernels in the
same process then launch about 5 times slower (measured: 26 us before, 140 us after; with the
OpenMP layer, 4.7 us before and after).  :func:`export_vdb` therefore writes in a child process
unless told otherwise (``steamlab-export``, a process of its own, writes in place).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

GRIDS = {"density": "steam", "temperature": "temperature", "vapor": "vapor"}


class VdbUnavailable(RuntimeError):
    """The optional OpenVDB writer is not installed."""


def _writer():
    os.environ.setdefault("ENABLE_QUADRANTS_HEADER_PRINT", "0")  # xuvdb's kernel runtime prints a banner
    try:
        import xuvdb
    except ImportError as exc:
        raise VdbUnavailable(
            f"VDB export needs the optional writer xuvdb: pip install 'steamlab[vdb]' (import failed: {exc})"
        ) from exc
    return xuvdb


def fields_path(source) -> Path:
    """``fields.nc`` of a run directory, or the file itself; FileNotFoundError naming what is missing."""
    p = Path(source)
    f = p / "fields.nc" if p.is_dir() else p
    if not f.exists():
        raise FileNotFoundError(
            f"{f} does not exist: give a run directory with a fields.nc, or a fields.nc "
            "(a run writes it unless output.fields_every < 0)"
        )
    return f


def export_vdb(source, out_dir=None, grids=tuple(GRIDS), prefix: str = "steam", isolate: bool = True) -> list[Path]:
    """Write one .vdb per saved frame of ``source`` (a run directory or its fields.nc) into
    ``out_dir`` (default ``<run dir>/vdb``); returns the paths, in step order.  With ``isolate``
    the writing happens in a child process (see the module docstring)."""
    unknown = [g for g in grids if g not in GRIDS]
    if unknown:
        raise ValueError(f"unknown VDB grid(s) {', '.join(unknown)}; allowed: {', '.join(GRIDS)}")
    f = fields_path(source)
    out = Path(out_dir) if out_dir is not None else f.parent / "vdb"
    if not isolate:
        return _export(f, out, tuple(grids), prefix)
    import importlib.util
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    if importlib.util.find_spec("xuvdb") is None:
        raise VdbUnavailable("VDB export needs the optional writer xuvdb: pip install 'steamlab[vdb]'")
    with ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn")) as pool:
        return pool.submit(_export, f, out, tuple(grids), prefix).result()


def _export(f: Path, out: Path, grids: tuple, prefix: str) -> list[Path]:
    import xarray as xr

    xuvdb = _writer()
    written = []
    with xr.open_dataset(f) as ds:
        h = float(ds.attrs.get("cell_size", float(ds["x_c"][1] - ds["x_c"][0]) if ds.sizes["x_c"] > 1 else 1.0))
        origin = tuple(float(ds[c][0]) for c in ("x_c", "y_c", "z_c"))
        out.mkdir(parents=True, exist_ok=True)
        frames = []
        solid = None
        if "solid" in ds.variables:
            solid = np.ascontiguousarray(ds["solid"].values.astype(np.float32).transpose(2, 1, 0))
        for it in range(ds.sizes["time"]):
            step, t = int(ds["step"][it]), float(ds["time"][it])
            vdb_grids = []
            for name in grids:
                a = np.ascontiguousarray(ds[GRIDS[name]].isel(time=it).values.astype(np.float32).transpose(2, 1, 0))
                vdb_grids.append(
                    xuvdb.VdbGrid.from_dense(
                        a, voxel_size=(h, h, h), origin_world=origin, background=0.0, name=name, grid_class="fog volume"
                    )
                )
                # the step as a double: xuvdb tags int64 metadata "int64_t", which OpenVDB does not know
                vdb_grids[-1].metadata.update(
                    {"steamlab_step": float(step), "steamlab_time": t, "steamlab_variable": GRIDS[name]}
                )
            if solid is not None:
                vdb_grids.append(
                    xuvdb.VdbGrid.from_dense(
                        solid,
                        voxel_size=(h, h, h),
                        origin_world=origin,
                        background=0.0,
                        name="solid",
                        grid_class="fog volume",
                    )
                )
                vdb_grids[-1].metadata.update(
                    {"steamlab_step": float(step), "steamlab_time": t, "steamlab_variable": "solid"}
                )
            path = out / f"{prefix}_{it + 1:04d}.vdb"
            tmp = path.with_suffix(".vdb.tmp")
            import warnings

            with warnings.catch_warnings():  # the temporary name lacks the .vdb suffix on purpose
                warnings.simplefilter("ignore")
                xuvdb.write_vdb(tmp, vdb_grids)
            os.replace(tmp, path)
            written.append(path)
            frames.append({"file": path.name, "step": step, "time": t})
    tmp = out / "frames.json.tmp"
    tmp.write_text(
        json.dumps({"source": str(f.resolve()), "voxel_size": h, "origin": origin, "frames": frames}, indent=2)
    )
    os.replace(tmp, out / "frames.json")
    return written
