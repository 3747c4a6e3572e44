"""The MAC (staggered) grid.

Arrays are indexed (z, y, x) = (k, j, i).  Cell (k, j, i) has its centre at
((i + 1/2) h, (j + 1/2) h, (k + 1/2) h); scalars (temperature, vapour, steam,
pressure) live there, shape (nz, ny, nx).  Velocity components live on the faces
normal to their axis and are one longer on it: ``u`` (nz, ny, nx + 1) at
(i h, (j + 1/2) h, (k + 1/2) h), ``v`` (nz, ny + 1, nx), ``w`` (nz + 1, ny, nx).
The domain is [0, nx h] x [0, ny h] x [0, nz h], z up.

Boundaries (docs/model.md#boundaries): the bottom (z = 0) is a wall carrying the water
surface (the emitter is the bottom cell layer).  The top (z = nz h) is ``open`` by
default (pressure 0 in the ghost cell above, air and droplets leave) or a ``wall``.
The four sides share one kind (``grid.sides``):

- ``wall``: zero normal velocity, zero-flux scalars, Neumann pressure (the default);
- ``periodic``: x = 0 is x = Lx (and y likewise); the last face of ``u`` (``v``) is a
  copy of the first, cell -1 is cell n - 1;
- ``open``: pressure 0 in the ghost cell outside, the normal face velocity is set by
  the projection, scalars have zero gradient across it and droplets leave through it.

Kernels take the integer codes of :attr:`MacGrid.codes`: (side x, side y, top), each
one of ``WALL``, ``PERIODIC``, ``OPEN``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SIDE_KINDS = ("wall", "periodic", "open")
TOP_KINDS = ("open", "wall")
WALL, PERIODIC, OPEN = 0, 1, 2
_CODE = {"wall": WALL, "periodic": PERIODIC, "open": OPEN}


@dataclass(frozen=True)
class MacGrid:
    nx: int
    ny: int
    nz: int
    h: float = 1.0
    sides: str = "wall"
    top: str = "open"

    def __post_init__(self) -> None:
        for name in ("nx", "ny", "nz"):
            n = getattr(self, name)
            if not isinstance(n, (int, np.integer)) or n < 1:
                raise ValueError(f"grid.{name} must be a positive integer, got {n!r}")
        if self.nz < 2:
            raise ValueError(f"grid needs nz >= 2 (a surface layer and air above it), got nz={self.nz}")
        if not (self.h > 0 and np.isfinite(self.h)):
            raise ValueError(f"grid.h must be a positive finite cell size, got {self.h!r}")
        if self.sides not in SIDE_KINDS:
            raise ValueError(f"grid.sides={self.sides!r} is not supported; allowed: {', '.join(SIDE_KINDS)}")
        if self.top not in TOP_KINDS:
            raise ValueError(f"grid.top={self.top!r} is not supported; allowed: {', '.join(TOP_KINDS)}")

    @classmethod
    def from_shape(cls, shape, h: float = 1.0, sides: str = "wall", top: str = "open") -> MacGrid:
        """From the config's ``grid.shape = [nx, ny, nz]``."""
        if len(shape) != 3:
            raise ValueError(f"grid.shape must be [nx, ny, nz], got {list(shape)!r}")
        nx, ny, nz = (int(s) for s in shape)
        return cls(nx, ny, nz, float(h), sides, top)

    @property
    def codes(self) -> tuple[int, int, int]:
        """Boundary codes (side x, side y, top) for the kernels: WALL, PERIODIC or OPEN."""
        return (_CODE[self.sides], _CODE[self.sides], _CODE[self.top])

    @property
    def closed(self) -> bool:
        """True when no boundary holds the pressure (no open side or top): p is defined up to a constant."""
        return self.sides != "open" and self.top != "open"

    @property
    def shape(self) -> tuple[int, int, int]:
        """Cell-centred array shape (nz, ny, nx)."""
        return (self.nz, self.ny, self.nx)

    @property
    def shape_u(self) -> tuple[int, int, int]:
        return (self.nz, self.ny, self.nx + 1)

    @property
    def shape_v(self) -> tuple[int, int, int]:
        return (self.nz, self.ny + 1, self.nx)

    @property
    def shape_w(self) -> tuple[int, int, int]:
        return (self.nz + 1, self.ny, self.nx)

    @property
    def ncells(self) -> int:
        return self.nx * self.ny * self.nz

    @property
    def nfaces(self) -> int:
        """Samples of the three face arrays u, v, w together."""
        return math.prod(self.shape_u) + math.prod(self.shape_v) + math.prod(self.shape_w)

    @property
    def cell_volume(self) -> float:
        return self.h**3

    @property
    def extent(self) -> tuple[float, float, float]:
        """Domain size (Lx, Ly, Lz)."""
        return (self.nx * self.h, self.ny * self.h, self.nz * self.h)

    def centres(self, axis: str) -> np.ndarray:
        n = {"x": self.nx, "y": self.ny, "z": self.nz}[axis]
        return (np.arange(n) + 0.5) * self.h

    def faces(self, axis: str) -> np.ndarray:
        n = {"x": self.nx, "y": self.ny, "z": self.nz}[axis]
        return np.arange(n + 1) * self.h

    def zeros(self, loc: str = "c", dtype=np.float64) -> np.ndarray:
        """A zero array at ``loc`` in {'c', 'u', 'v', 'w'}."""
        shp = {"c": self.shape, "u": self.shape_u, "v": self.shape_v, "w": self.shape_w}[loc]
        return np.zeros(shp, dtype=dtype)
