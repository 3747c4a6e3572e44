"""NetCDF writers for one run: ``diagnostics.nc`` (a record per step, synced) and ``fields.nc``.

Both files grow along an unlimited ``time`` dimension and are synced after every
record, so a killed run keeps every finished record (netCDF4 behaviour checked in
docs/outputs.md#conventions).  Coordinates follow CF and xgcm: cell centres ``x_c, y_c, z_c``
and faces ``x_f, y_f, z_f`` with ``c_grid_axis_shift = -0.5``.
"""

from __future__ import annotations

from pathlib import Path

import netCDF4

from steamlab.core.grid import MacGrid


def _attrs(var, units: str, long_name: str) -> None:
    var.units = units
    var.long_name = long_name


class DiagnosticsWriter:
    """One record per step of scalar diagnostics along ``time``."""

    def __init__(self, path: Path, names: dict[str, tuple[str, str]], attrs: dict, time_units: str = "1"):
        self.path = Path(path)
        self.ds = netCDF4.Dataset(self.path, "w", format="NETCDF4")
        self.ds.setncatts(attrs)
        self.ds.createDimension("time", None)
        t = self.ds.createVariable("time", "f8", ("time",))
        _attrs(t, time_units, "simulation time at the end of the step" + (" (grid units)" if time_units == "1" else ""))
        t.axis = "T"
        s = self.ds.createVariable("step", "i8", ("time",))
        _attrs(s, "1", "step number (1-based)")
        self.vars = {}
        for name, (units, long_name) in names.items():
            dt = "i8" if name in ("particle_count", "pressure_iterations", "diffusion_substeps") else "f8"
            v = self.ds.createVariable(name, dt, ("time",))
            _attrs(v, units, long_name)
            self.vars[name] = v
        self.n = 0

    def write(self, step: int, time: float, values: dict[str, float]) -> None:
        n = self.n
        self.ds["time"][n] = time
        self.ds["step"][n] = step
        for name, v in self.vars.items():
            v[n] = values[name]
        self.n += 1
        self.ds.sync()

    def close(self) -> None:
        if self.ds.isopen():
            self.ds.close()


FIELDS = {
    "temperature": ("T", "c", "1", "air temperature (grid units; ambient T_a)"),
    "vapor": ("qv", "c", "1", "water vapour density (grid units)"),
    "steam": ("steam", "c", "1", "condensed water (steam) density deposited from the droplets"),
    "pressure": ("p", "c", "1", "pressure (kinematic, grid units)"),
    "u": ("u", "u", "h / time", "x velocity on x faces"),
    "v": ("v", "v", "h / time", "y velocity on y faces"),
    "w": ("w", "w", "h / time", "z velocity on z faces (z up)"),
}
SI_FIELD_UNITS = {
    "temperature": "K",
    "vapor": "kg m-3",
    "steam": "kg m-3",
    "pressure": "m2 s-2",
    "u": "m s-1",
    "v": "m s-1",
    "w": "m s-1",
}
DIMS = {"c": ("z_c", "y_c", "x_c"), "u": ("z_c", "y_c", "x_f"), "v": ("z_c", "y_f", "x_c"), "w": ("z_f", "y_c", "x_c")}


class FieldsWriter:
    """Snapshots of the 3-D fields along ``time``, a variable per field, of type ``dtype`` on disk
    (``f8`` or ``f4``: output.fields_precision, docs/outputs.md#fields)."""

    def __init__(self, path: Path, grid: MacGrid, attrs: dict, dtype: str = "f4", units: str = "grid", solid=None):
        si = units == "SI"
        self.path = Path(path)
        self.ds = ds = netCDF4.Dataset(self.path, "w", format="NETCDF4")
        ds.setncatts(attrs)
        ds.setncattr("cell_size", float(grid.h))
        ds.createDimension("time", None)
        for ax in "xyz":
            n = {"x": grid.nx, "y": grid.ny, "z": grid.nz}[ax]
            ds.createDimension(f"{ax}_c", n)
            ds.createDimension(f"{ax}_f", n + 1)
            c = ds.createVariable(f"{ax}_c", "f8", (f"{ax}_c",))
            c[:] = grid.centres(ax)
            _attrs(c, "m" if si else "h", f"{ax} of cell centres")
            c.axis = ax.upper()
            f = ds.createVariable(f"{ax}_f", "f8", (f"{ax}_f",))
            f[:] = grid.faces(ax)
            _attrs(f, "m" if si else "h", f"{ax} of cell faces")
            f.axis = ax.upper()
            f.c_grid_axis_shift = -0.5
        t = ds.createVariable("time", "f8", ("time",))
        _attrs(t, "s" if si else "1", "simulation time" if si else "simulation time (grid units)")
        t.axis = "T"
        s = ds.createVariable("step", "i8", ("time",))
        _attrs(s, "1", "step number")
        s2 = ds.createVariable("particle_count", "i8", ("time",))
        _attrs(s2, "1", "number of live steam droplets")
        for name, (_, loc, unit, long_name) in FIELDS.items():
            v = ds.createVariable(name, dtype, ("time",) + DIMS[loc], zlib=True, complevel=1)
            if si:
                unit, long_name = (
                    SI_FIELD_UNITS[name],
                    long_name.replace(" (grid units)", "").replace("grid units; ", "").replace(", grid units", ""),
                )
            _attrs(v, unit, long_name)
        if solid is not None:  # static: the solid obstacles' cells
            m = ds.createVariable("solid", "u1", DIMS["c"], zlib=True, complevel=1)
            m[:] = solid
            _attrs(m, "1", "1 in the cells of a solid obstacle (scene.solids), else 0")
        self.n = 0

    def write(self, state, steam=None) -> None:
        """One snapshot of ``state``; ``steam`` (density per h^3, on cell centres), if given, is
        written instead of ``state.steam`` (the Fields output passes the live droplets' deposit)."""
        n = self.n
        self.ds["time"][n] = state.time
        self.ds["step"][n] = state.step
        self.ds["particle_count"][n] = state.droplets.n
        for name, (attr, *_rest) in FIELDS.items():
            self.ds[name][n] = steam if (name == "steam" and steam is not None) else getattr(state, attr)
        self.n += 1
        self.ds.sync()

    def close(self) -> None:
        if self.ds.isopen():
            self.ds.close()


def open_run(path):
    """The run's datasets as a dict {'diagnostics': xr.Dataset, 'fields': xr.Dataset (if written)}."""
    import xarray as xr

    p = Path(path)
    out = {}
    for name in ("diagnostics", "fields"):
        f = p / f"{name}.nc"
        if f.exists():
            out[name] = xr.open_dataset(f)
    if not out:
        raise FileNotFoundError(f"no diagnostics.nc or fields.nc in {p}")
    return out
