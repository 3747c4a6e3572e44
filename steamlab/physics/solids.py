"""Solid obstacles: a cell mask built from a scene's shapes, and what flow may cross.

A scene places solids (a cup's wall, a pool's stones, a lid) as a list of shapes in
``scene.solids``; a cell is solid when its centre lies inside one.  Positions and sizes
are fractions of the domain's extent (x, y, z), so a scene keeps its look at any
resolution; a cylinder's radii are fractions of the x extent::

    {shape: box, lo: [x0, y0, z0], hi: [x1, y1, z1]}
    {shape: cylinder, centre: [x, y], radius: r, inner: r_in, z: [z0, z1]}  # inner > 0: a tube

``scene.water`` (a shape, its z ignored) restricts the water surface, the emitting bottom
cell layer, to the columns whose centre lies inside it (``{shape: floor}``, the default: the
whole floor); solid bottom cells never emit.

A face is *open* when flow may cross it: an interior face between two fluid cells, a
periodic side's face between two fluid cells, or an open side's or top's face of a fluid
cell; a wall face never is.  Solids are at rest, so the pressure projection sets every
face that is not open to zero normal velocity; then a flux-form scheme moves nothing
through a solid's walls, and the solid cells keep their initial values exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from steamlab.core.grid import OPEN, PERIODIC, MacGrid
from steamlab.kernels.jit import jit

SHAPES = ("box", "cylinder")


class SolidsError(ValueError):
    """A scene's solids or water that cannot be built; the message names the key."""


def _vec(shape, key: str, name: str, n: int) -> np.ndarray:
    a = np.asarray(list(shape.get(name, [])), dtype=np.float64)
    if a.shape != (n,) or not np.isfinite(a).all():
        raise SolidsError(f"{key}.{name}={list(a)!r} is not allowed: give {n} finite fractions of the domain extent")
    return a


def inside(shape, key: str, grid: MacGrid, x, y, z) -> np.ndarray:
    """Whether the points (x, y, z) (length units, broadcastable) lie inside ``shape`` (a mapping)."""
    kind = shape.get("shape")
    Lx, Ly, Lz = grid.extent
    if kind == "box":
        lo = _vec(shape, key, "lo", 3) * (Lx, Ly, Lz)
        hi = _vec(shape, key, "hi", 3) * (Lx, Ly, Lz)
        if np.any(hi <= lo):
            raise SolidsError(f"{key}: hi={list(shape['hi'])} must exceed lo={list(shape['lo'])} on every axis")
        return (x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1]) & (z >= lo[2]) & (z <= hi[2])
    if kind == "cylinder":
        cx, cy = _vec(shape, key, "centre", 2) * (Lx, Ly)
        z0, z1 = _vec(shape, key, "z", 2) * Lz
        r, r_in = float(shape.get("radius", 0.0)) * Lx, float(shape.get("inner", 0.0)) * Lx
        if not (r > 0 and 0 <= r_in < r and z1 > z0):
            raise SolidsError(
                f"{key}: a cylinder needs radius > inner >= 0 and z[1] > z[0], got radius="
                f"{shape.get('radius')}, inner={shape.get('inner')}, z={list(shape.get('z', []))}"
            )
        d2 = (x - cx) ** 2 + (y - cy) ** 2
        return (d2 <= r * r) & (d2 >= r_in * r_in) & (z >= z0) & (z <= z1)
    raise SolidsError(f"{key}.shape={kind!r} is not allowed: one of {', '.join(SHAPES)}")


@jit
def _open_faces(solid, fu, fv, fw, bx, by, bt):
    """Fill the face masks (1: flow may cross) from the solid cells and the boundary codes."""
    nz, ny, nx = solid.shape
    for k in range(nz):
        for j in range(ny):
            for i in range(nx + 1):
                if 0 < i < nx:
                    fu[k, j, i] = 1 if solid[k, j, i - 1] == 0 and solid[k, j, i] == 0 else 0
                elif bx == PERIODIC:
                    fu[k, j, i] = 1 if solid[k, j, 0] == 0 and solid[k, j, nx - 1] == 0 else 0
                elif bx == OPEN:
                    fu[k, j, i] = 1 if solid[k, j, 0 if i == 0 else nx - 1] == 0 else 0
                else:
                    fu[k, j, i] = 0
    for k in range(nz):
        for j in range(ny + 1):
            for i in range(nx):
                if 0 < j < ny:
                    fv[k, j, i] = 1 if solid[k, j - 1, i] == 0 and solid[k, j, i] == 0 else 0
                elif by == PERIODIC:
                    fv[k, j, i] = 1 if solid[k, 0, i] == 0 and solid[k, ny - 1, i] == 0 else 0
                elif by == OPEN:
                    fv[k, j, i] = 1 if solid[k, 0 if j == 0 else ny - 1, i] == 0 else 0
                else:
                    fv[k, j, i] = 0
    for k in range(nz + 1):
        for j in range(ny):
            for i in range(nx):
                if 0 < k < nz:
                    fw[k, j, i] = 1 if solid[k - 1, j, i] == 0 and solid[k, j, i] == 0 else 0
                elif k == nz and bt == OPEN:
                    fw[k, j, i] = 1 if solid[nz - 1, j, i] == 0 else 0
                else:
                    fw[k, j, i] = 0


@jit
def mask_faces(u, v, w, fu, fv, fw):
    """Zero the normal velocity of every face that is not open (the solids' and the walls')."""
    for a, f in ((u, fu), (v, fv), (w, fw)):
        fa = a.ravel()
        ff = f.ravel()
        for n in range(fa.size):
            if ff[n] == 0:
                fa[n] = 0.0


@jit
def max_closed_face_speed(u, v, w, fu, fv, fw):
    """The largest |normal velocity| on a face that is not open (0 after a masked projection)."""
    m = 0.0
    for a, f in ((u, fu), (v, fv), (w, fw)):
        fa = a.ravel()
        ff = f.ravel()
        for n in range(fa.size):
            if ff[n] == 0:
                m = max(m, abs(fa[n]))
    return m


@dataclass
class Solids:
    """The solid cells of a run and its open faces (uint8 masks on the MAC layout)."""

    grid: MacGrid
    cell: np.ndarray  # (nz, ny, nx): 1 solid
    fu: np.ndarray  # (nz, ny, nx + 1): 1 open
    fv: np.ndarray  # (nz, ny + 1, nx)
    fw: np.ndarray  # (nz + 1, ny, nx)
    water: np.ndarray  # (ny, nx): 1 where the bottom cell is water surface

    @classmethod
    def from_mask(cls, grid: MacGrid, cell: np.ndarray, water: np.ndarray | None = None) -> Solids:
        cell = np.ascontiguousarray(cell, dtype=np.uint8)
        if cell.shape != grid.shape:
            raise SolidsError(f"solid mask has shape {cell.shape}, the grid needs {grid.shape}")
        fu, fv, fw = (np.zeros(s, np.uint8) for s in (grid.shape_u, grid.shape_v, grid.shape_w))
        _open_faces(cell, fu, fv, fw, *grid.codes)
        if water is None:
            water = np.ones((grid.ny, grid.nx), np.uint8)
        water = np.ascontiguousarray(water, dtype=np.uint8) * (cell[0] == 0)
        return cls(grid, cell, fu, fv, fw, water.astype(np.uint8))

    @property
    def count(self) -> int:
        return int(self.cell.sum())

    def contains(self, x, y, z) -> np.ndarray:
        """Whether the points (length units) lie in a solid cell (the cell as the droplet kernels find it,
        floor(x * (1 / h)), so that both agree on a point within an ulp of a face)."""
        g = self.grid
        inv_h = 1.0 / g.h
        idx = [
            np.clip(np.floor(np.asarray(c) * inv_h).astype(np.int64), 0, n - 1)
            for c, n in ((z, g.nz), (y, g.ny), (x, g.nx))
        ]
        return self.cell[idx[0], idx[1], idx[2]] == 1


def _plain(shape):
    if shape is None:
        return None
    from omegaconf import OmegaConf

    return OmegaConf.to_container(shape) if OmegaConf.is_config(shape) else dict(shape)


def build_solids(scene, grid: MacGrid) -> Solids | None:
    """The run's solids from ``scene.solids`` and ``scene.water``; None when the scene has neither
    (then nothing in the step changes). Raises SolidsError naming the shape that is wrong."""
    shapes = [_plain(s) for s in (scene.get("solids") or [])]
    water_shape = _plain(scene.get("water"))
    if water_shape is not None and water_shape.get("shape") == "floor":  # the default: the whole floor
        water_shape = None
    if not shapes and water_shape is None:
        return None
    z, y, x = np.meshgrid(grid.centres("z"), grid.centres("y"), grid.centres("x"), indexing="ij")
    cell = np.zeros(grid.shape, np.uint8)
    for n, shape in enumerate(shapes):
        key = f"scene.solids[{n}]"
        mine = inside(shape, key, grid, x, y, z)
        if not mine.any():
            raise SolidsError(
                f"{key} ({shape.get('shape')}) covers no cell centre at grid.shape="
                f"{[grid.nx, grid.ny, grid.nz]}; make it at least one cell thick"
            )
        cell |= mine.astype(np.uint8)
    water = None
    if water_shape is not None:
        # its footprint: z is ignored
        flat = dict(water_shape, z=[0.0, 1.0])
        if flat.get("shape") == "box" and len(flat.get("lo", [])) == 3 and len(flat.get("hi", [])) == 3:
            flat["lo"], flat["hi"] = [*flat["lo"][:2], 0.0], [*flat["hi"][:2], 1.0]
        water = inside(flat, "scene.water", grid, x[0], y[0], np.full_like(x[0], 0.5 * grid.extent[2]))
        water = water.astype(np.uint8)
    solids = Solids.from_mask(grid, cell, water)
    if not solids.water.any():
        raise SolidsError("scene.water covers no fluid bottom cell: the water surface would be empty")
    if cell.all():
        raise SolidsError("scene.solids fill the whole domain")
    return solids
