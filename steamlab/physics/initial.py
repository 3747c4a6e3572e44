"""Initial fields and droplets (``scene.initial``, ``scene.droplets``): the run's state at t = 0
instead of the room at rest (docs/scenes.md#validation).

Scalars (``scene.initial.T``, ``scene.initial.qv``) are the room's value (T_a, qv_ambient) plus a
named shape sampled at the cell centres, or a field read from a NetCDF file (which replaces it):

- ``blob``: a sphere of ``amplitude`` over the background at ``centre`` (fractions of the extent),
  ``profile=tophat`` inside ``radius`` or ``gaussian`` A exp(-r^2 / (2 R^2)) with R = ``radius``;
  ``radius`` is a fraction of the x extent;
- ``zalesak``: Zalesak's (1979) slotted disk in ``plane`` (extruded along the third axis): the
  disk of ``radius`` at ``centre`` minus a slot of width ``slot[0]`` rising ``slot[1]`` from
  the disk's lower edge (fractions of the plane's smaller extent), ``amplitude`` inside, 0 outside;
- ``netcdf``: ``variable`` of ``path`` (record ``time_index`` along ``time`` if it has one), shape
  (nz, ny, nx), e.g. ``temperature`` or ``vapor`` of a run's fields.nc.

The velocity (``scene.initial.velocity``, in h / time) is sampled on the faces. The 2-D fields
come from a stream function psi on the cell edges of ``plane`` (a, b) with comp_a = d psi / db and
comp_b = -d psi / da as one-sided differences, so their discrete divergence is zero to round-off
and psi = const on a wall keeps the wall's normal velocity exactly 0:

- ``taylor_green``: psi = (U / k_b) sin(k_a a) sin(k_b b), k = pi m / L with ``modes`` = (m_a, m_b)
  half-wavelengths across the box, U = ``amplitude``: the steady inviscid Taylor-Green vortex,
  whose kinetic energy decays as exp(-2 nu (k_a^2 + k_b^2) t) with free-slip walls;
- ``rotation``: a rigid rotation at angular speed ``omega`` (rad / time, counter-clockwise in the
  plane) about ``centre`` out to ``radius`` (fraction of the plane's smaller extent), its speed then
  falling linearly to 0 at the nearest wall, so no air crosses a wall (Zalesak's disk turns in it);
- ``uniform``: the constant ``velocity`` [U, V, W] (needs periodic or open sides; W = 0, the floor
  is a wall);
- ``netcdf``: ``u``, ``v`` and ``w`` of ``path`` on their faces.

Droplets (``scene.droplets``): each entry is a block of count[0] x count[1] x count[2] droplets of
``mass`` and ``velocity``, spread evenly (at the centres of a count-grid) over ``size`` (fractions of
the extent) about ``position``; the default count [1, 1, 1] is one droplet at ``position``.

All sampling is vectorised numpy at set-up; nothing here runs while stepping.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from steamlab.core.config import PLANES, SCALAR_SHAPES, VELOCITY_SHAPES, ConfigError
from steamlab.core.grid import MacGrid

AXIS = {"x": 2, "y": 1, "z": 0}  # array axis of each coordinate (arrays are (z, y, x))
EXTENT = {"x": 0, "y": 1, "z": 2}  # index into grid.extent
__all__ = ["PLANES", "InitialState", "droplet_arrays", "scalar_field", "velocity_field"]


def _coords(grid: MacGrid, axis: str, loc: str) -> np.ndarray:
    return grid.faces(axis) if loc == "f" else grid.centres(axis)


def _mesh(grid: MacGrid, locs: dict[str, str]):
    """Coordinates (z, y, x) broadcastable to the array at ``locs`` (axis -> 'c' or 'f')."""
    z = _coords(grid, "z", locs["z"])[:, None, None]
    y = _coords(grid, "y", locs["y"])[None, :, None]
    x = _coords(grid, "x", locs["x"])[None, None, :]
    return x, y, z


def _point(spec, grid: MacGrid) -> np.ndarray:
    c = np.asarray(list(spec.centre), dtype=float)
    return c * np.asarray(grid.extent)


def blob(spec, grid: MacGrid) -> np.ndarray:
    """The blob's excess over the background at the cell centres (units of the field)."""
    x, y, z = _mesh(grid, {"x": "c", "y": "c", "z": "c"})
    cx, cy, cz = _point(spec, grid)
    r2 = (x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2
    R = float(spec.radius) * grid.extent[0]
    A = float(spec.amplitude)
    if spec.profile == "tophat":
        return np.where(r2 <= R * R, A, 0.0)
    return A * np.exp(-r2 / (2.0 * R * R))


def zalesak(spec, grid: MacGrid, angle: float = 0.0, about=None) -> np.ndarray:
    """Zalesak's slotted disk in ``spec.plane``: ``amplitude`` inside, 0 outside, at the cell centres;
    turned counter-clockwise by ``angle`` (rad) about the point ``about`` (fractions, x, y, z) if given,
    which is the exact solution in a rigid rotation."""
    a_ax, b_ax = spec.plane[0], spec.plane[1]
    x, y, z = _mesh(grid, {"x": "c", "y": "c", "z": "c"})
    coord = {"x": x, "y": y, "z": z}
    ext = grid.extent
    La, Lb = ext[EXTENT[a_ax]], ext[EXTENT[b_ax]]
    ca, cb = float(spec.centre[EXTENT[a_ax]]) * La, float(spec.centre[EXTENT[b_ax]]) * Lb
    L = min(La, Lb)
    R = float(spec.radius) * L
    w, depth = float(spec.slot[0]) * L, float(spec.slot[1]) * L
    a, b = coord[a_ax], coord[b_ax]
    angle = math.remainder(float(angle), 2.0 * math.pi)
    if abs(angle) < 1e-9:  # whole turns: the disk itself, without rounding the cells on its edges
        angle = 0.0
    if angle:  # a point is in the turned disk when turning it back lands it in the disk
        oa, ob = float(about[EXTENT[a_ax]]) * La, float(about[EXTENT[b_ax]]) * Lb
        c, s_ = math.cos(angle), math.sin(angle)
        a, b = oa + c * (a - oa) + s_ * (b - ob), ob - s_ * (a - oa) + c * (b - ob)
    disk = (a - ca) ** 2 + (b - cb) ** 2 <= R * R
    slot = (np.abs(a - ca) <= 0.5 * w) & (b <= cb - R + depth)
    out = np.where(disk & ~slot, float(spec.amplitude), 0.0)
    return np.broadcast_to(out, grid.shape).copy()


def _read_netcdf(path: str, variable: str, time_index: int, expected: tuple, key: str, grid: MacGrid) -> np.ndarray:
    """``variable`` of the NetCDF file ``path`` as float64, checked against ``expected`` (the grid's shape)."""
    import netCDF4

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{key}.path={path!r} is not a file: give a NetCDF file such as a run's fields.nc")
    try:
        ds = netCDF4.Dataset(p, "r")
    except OSError as exc:
        raise ConfigError(f"{key}.path={path!r} is not a readable NetCDF file ({exc})") from None
    with ds:
        if variable not in ds.variables:
            raise ConfigError(
                f"{key}.variable={variable!r} is not in {path}; it holds: {', '.join(sorted(ds.variables))}"
            )
        var = ds.variables[variable]
        dims = var.dimensions
        data = var
        if dims and dims[0] == "time":
            n = var.shape[0]
            if not -n <= time_index < n:
                raise ConfigError(
                    f"{key}.time_index={time_index} is out of range: {variable} of {path} has {n} record(s)"
                )
            data = var[time_index]
        arr = np.asarray(np.ma.filled(data[...], np.nan), dtype=np.float64)
    if arr.shape != tuple(expected):
        raise ConfigError(
            f"{key}: {variable} of {path} has shape {arr.shape} (z, y, x), but grid.shape="
            f"[{grid.nx}, {grid.ny}, {grid.nz}] needs {tuple(expected)}"
        )
    if not np.isfinite(arr).all():
        raise ConfigError(f"{key}: {variable} of {path} holds non-finite values")
    return arr


def scalar_field(spec, grid: MacGrid, background: float, key: str) -> np.ndarray | None:
    """The initial scalar field of ``spec`` (None for shape ``none``): background + shape, or the file's field."""
    kind = str(spec.shape)
    if kind == "none":
        return None
    if kind == "blob":
        return background + blob(spec, grid)
    if kind == "zalesak":
        return background + zalesak(spec, grid)
    if kind == "netcdf":
        return _read_netcdf(str(spec.path), str(spec.variable), int(spec.time_index), grid.shape, key, grid)
    raise ConfigError(f"{key}.shape={kind!r} is not allowed: one of {', '.join(SCALAR_SHAPES)}")


def _extrude(a2: np.ndarray, a_ax: str, b_ax: str, shape3: tuple) -> np.ndarray:
    """A 2-D array indexed (b, a) as a 3-D (z, y, x) array of ``shape3``, constant along the third axis."""
    c_ax = ({"x", "y", "z"} - {a_ax, b_ax}).pop()
    axes = (AXIS[c_ax], AXIS[b_ax], AXIS[a_ax])  # the array axis of each dimension of a2[None]
    perm = [axes.index(k) for k in range(3)]
    return np.ascontiguousarray(np.broadcast_to(np.transpose(a2[None], perm), shape3))


def stream_velocity(psi: np.ndarray, plane: str, grid: MacGrid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Face velocities (u, v, w) of a stream function ``psi`` on the edges of ``plane`` (indexed (b, a),
    faces along both): comp_a = d psi / db, comp_b = -d psi / da; discretely divergence-free."""
    a_ax, b_ax = plane[0], plane[1]
    h = grid.h
    comp_a = (psi[1:, :] - psi[:-1, :]) / h  # (b centres, a faces)
    comp_b = -(psi[:, 1:] - psi[:, :-1]) / h  # (b faces, a centres)
    out = {c: grid.zeros(c) for c in "uvw"}
    name = {"x": "u", "y": "v", "z": "w"}
    out[name[a_ax]] = _extrude(comp_a, a_ax, b_ax, out[name[a_ax]].shape)
    out[name[b_ax]] = _extrude(comp_b, a_ax, b_ax, out[name[b_ax]].shape)
    return out["u"], out["v"], out["w"]


def _plane_edges(spec, grid: MacGrid):
    """The plane's axes, extents and the edge coordinates a (1, na+1), b (nb+1, 1)."""
    a_ax, b_ax = spec.plane[0], spec.plane[1]
    a = grid.faces(a_ax)[None, :]
    b = grid.faces(b_ax)[:, None]
    ext = grid.extent
    return a_ax, b_ax, a, b, ext[EXTENT[a_ax]], ext[EXTENT[b_ax]]


def taylor_green(spec, grid: MacGrid):
    """The Taylor-Green vortex of ``spec`` on the faces (see the module docstring); also its k^2."""
    a_ax, b_ax, a, b, La, Lb = _plane_edges(spec, grid)
    ka, kb = math.pi * int(spec.modes[0]) / La, math.pi * int(spec.modes[1]) / Lb
    psi = (float(spec.amplitude) / kb) * np.sin(ka * a) * np.sin(kb * b)
    return stream_velocity(psi, spec.plane, grid)


def rotation_psi(r: np.ndarray, omega: float, R1: float, R2: float) -> np.ndarray:
    """Stream function of a rigid rotation out to R1 whose speed falls linearly to 0 at R2 (then still)."""
    inner = -0.5 * omega * r * r
    psi1 = -0.5 * omega * R1 * R1
    rr = np.minimum(r, R2)
    taper = psi1 - omega * R1 * ((R2 * rr - 0.5 * rr * rr) - (R2 * R1 - 0.5 * R1 * R1)) / (R2 - R1)
    return np.where(r <= R1, inner, taper)


def rotation(spec, grid: MacGrid, key: str = "scene.initial.velocity"):
    """The rigid rotation of ``spec`` on the faces (see the module docstring)."""
    a_ax, b_ax, a, b, La, Lb = _plane_edges(spec, grid)
    ca = float(spec.centre[EXTENT[a_ax]]) * La
    cb = float(spec.centre[EXTENT[b_ax]]) * Lb
    R1 = float(spec.radius) * min(La, Lb)
    R2 = min(ca, La - ca, cb, Lb - cb)
    if not R1 < R2:
        raise ConfigError(
            f"{key}.radius={spec.radius!r} is not allowed: the rigid core (radius {R1:g}) must end before "
            f"the nearest wall ({R2:g} from the centre), where the rotation must have stopped"
        )
    r = np.sqrt((a - ca) ** 2 + (b - cb) ** 2)
    return stream_velocity(rotation_psi(r, float(spec.omega), R1, R2), spec.plane, grid)


def velocity_field(spec, grid: MacGrid, key: str = "scene.initial.velocity"):
    """The initial face velocities (u, v, w) of ``spec``, or None for shape ``none``."""
    kind = str(spec.shape)
    if kind == "none":
        return None
    if kind in ("taylor_green", "rotation") and grid.sides == "periodic":
        for ax, m in zip(spec.plane, spec.modes if kind == "taylor_green" else (0, 0)):
            if ax != "z" and int(m) % 2:
                raise ConfigError(
                    f"{key}.modes={list(spec.modes)} is not allowed with grid.sides=periodic: the mode along "
                    f"{ax} must be even (whole wavelengths across the periodic box)"
                )
    if kind == "taylor_green":
        return taylor_green(spec, grid)
    if kind == "rotation":
        return rotation(spec, grid, key)
    if kind == "uniform":
        U, V, W = (float(c) for c in spec.velocity)
        if (U or V) and grid.sides == "wall":
            raise ConfigError(
                f"{key}.velocity={list(spec.velocity)} is not allowed with grid.sides=wall: a horizontal wind "
                "would cross the side walls; use grid.sides=periodic or open"
            )
        u, v, w = grid.zeros("u"), grid.zeros("v"), grid.zeros("w")
        u.fill(U)
        v.fill(V)
        if W:
            raise ConfigError(f"{key}.velocity={list(spec.velocity)} is not allowed: W must be 0 (the floor is a wall)")
        return u, v, w
    if kind == "netcdf":
        p, ti = str(spec.path), int(spec.time_index)
        return tuple(_read_netcdf(p, c, ti, getattr(grid, "shape_" + c), key, grid) for c in "uvw")
    raise ConfigError(f"{key}.shape={kind!r} is not allowed: one of {', '.join(VELOCITY_SHAPES)}")


def droplet_arrays(specs, grid: MacGrid) -> dict[str, np.ndarray]:
    """The droplets of ``scene.droplets`` as arrays x, y, z (h), vx, vy, vz (h / time), m (mass)."""
    cols = {k: [] for k in ("x", "y", "z", "vx", "vy", "vz", "m")}
    ext = np.asarray(grid.extent)
    for n, d in enumerate(specs):
        count = [int(c) for c in d.count]
        size = np.asarray(list(d.size), dtype=float)
        pos = np.asarray(list(d.position), dtype=float)
        offs = [(np.arange(c) + 0.5) / c - 0.5 for c in count]
        fx, fy, fz = np.meshgrid(*offs, indexing="ij")
        frac = pos[:, None] + size[:, None] * np.stack([fx.ravel(), fy.ravel(), fz.ravel()])
        if not ((frac > 0.0) & (frac < 1.0)).all():
            raise ConfigError(
                f"scene.droplets[{n}]: position={list(d.position)} with size={list(d.size)} puts droplets on or "
                "outside the domain; every droplet must lie strictly inside (fractions in (0, 1))"
            )
        xyz = frac * ext[:, None]
        for k, row in zip("xyz", xyz):
            cols[k].append(row)
        for k, c in zip(("vx", "vy", "vz"), d.velocity):
            cols[k].append(np.full(xyz.shape[1], float(c)))
        cols["m"].append(np.full(xyz.shape[1], float(d.mass)))
    return {k: np.concatenate(v) if v else np.zeros(0) for k, v in cols.items()}


class InitialState:
    """The initial fields and droplets of a scene, sampled at set-up (errors name the key before any
    work); ``apply(state)`` writes them over the room at rest."""

    def __init__(self, scene, grid: MacGrid, capacity: int, solids=None):
        init = scene.get("initial")
        self.T = self.qv = self.velocity = None
        if init is not None:
            self.T = scalar_field(init.T, grid, float(scene.T_a), "scene.initial.T")
            self.qv = scalar_field(init.qv, grid, float(scene.qv_ambient), "scene.initial.qv")
            self.velocity = velocity_field(init.velocity, grid)
        if self.qv is not None and self.qv.min() < 0:
            raise ConfigError(
                f"scene.initial.qv gives a vapour density down to {self.qv.min():g}: it must stay >= 0 "
                "(qv_ambient + amplitude >= 0)"
            )
        if self.T is not None and str(scene.saturation) == "thesis" and (self.T + float(scene.S_s)).min() <= 0:
            raise ConfigError(
                "scene.initial.T makes T + scene.S_s <= 0 somewhere: the saturation formula (2.9) needs > 0"
            )
        specs = list(scene.get("droplets") or [])
        self.droplets = droplet_arrays(specs, grid) if specs else None
        if self.droplets is not None:
            n = self.droplets["m"].size
            if n > capacity:
                raise ConfigError(
                    f"scene.droplets holds {n} droplets, more than the droplet arrays' capacity {capacity} "
                    "(scene.max_particles; scene.terms.particles must be true)"
                )
            if solids is not None:
                inv = 1.0 / grid.h
                i = np.clip((self.droplets["x"] * inv).astype(int), 0, grid.nx - 1)
                j = np.clip((self.droplets["y"] * inv).astype(int), 0, grid.ny - 1)
                k = np.clip((self.droplets["z"] * inv).astype(int), 0, grid.nz - 1)
                if solids.cell[k, j, i].any():
                    raise ConfigError("scene.droplets places a droplet inside a solid obstacle (scene.solids)")

    @property
    def empty(self) -> bool:
        return self.T is None and self.qv is None and self.velocity is None and self.droplets is None

    def apply(self, state) -> None:
        """Write the initial fields and droplets into ``state`` (after the room at rest, before the emitter)."""
        if self.T is not None:
            state.T[...] = self.T
        if self.qv is not None:
            state.qv[...] = self.qv
        if self.velocity is not None:
            for c, a in zip("uvw", self.velocity):
                getattr(state, c)[...] = a
        if self.droplets is not None:
            d = state.droplets
            n = self.droplets["m"].size
            for k, a in self.droplets.items():
                getattr(d, k)[:n] = a
            d.n = n
