"""Shared machinery of the error-correcting semi-Lagrangian schemes (MacCormack, BFECC).

Both combine forward and backward linear semi-Lagrangian steps (kernels/backtrace) and
then limit the result to the extrema of the 8 samples around each departure point, so
they create no new extrema.  Scratch arrays are allocated once per field shape.
"""

from __future__ import annotations

import numpy as np

from steamlab.advection.semi_lagrangian import BACKTRACES, check_array
from steamlab.advection.velocity import VelocityAdvection, velocity_bytes
from steamlab.core.protocols import EVERY_BOX
from steamlab.kernels.backtrace import OFF_C, advect_linear, limit_to_departure
from steamlab.kernels.interp import periodic_mask


class CorrectedScheme:
    """Base: ``_step(q, off, u, v, w, s, box, out)`` is the scheme; this class does checks and buffers.

    ``box`` = (nx, ny, nz, per, opn, inflow): the domain in cells, the periodic-axes mask and
    the open-side inflow (kernels/backtrace.py).  The velocity goes by ``velocity`` and
    ``velocity_pressure`` (:mod:`steamlab.advection.velocity`); the scheme's own by default.
    """

    revert = 1
    CAPABILITIES = EVERY_BOX

    @classmethod
    def memory_bytes(cls, params, grid, itemsize: int, **context) -> int:
        """Two scratch arrays per sample shape (cells, u, v, w) and the velocity's own (admission control)."""
        return 2 * (grid.ncells + grid.nfaces) * itemsize + velocity_bytes(params, grid, itemsize, cls.plugin_name)

    def __init__(self, params, grid=None, dtype=np.float64, **context) -> None:
        if params.backtrace not in BACKTRACES:
            raise ValueError(
                f"advection.backtrace={params.backtrace!r} is not supported; allowed: {', '.join(BACKTRACES)}"
            )
        self.params = params
        self._rk2 = int(params.backtrace == "rk2")
        self._scratch: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self.dtype = dtype
        if grid is not None:
            for shp in (grid.shape, grid.shape_u, grid.shape_v, grid.shape_w):
                self._buffers(shp)
        self._velocity = VelocityAdvection(self, params, grid=grid, dtype=dtype, **context)
        self.uses_pressure = self._velocity.trapezoidal  # the stepper then passes the previous pressure

    def _buffers(self, shape):
        if shape not in self._scratch:
            self._scratch[shape] = (np.zeros(shape, self.dtype), np.zeros(shape, self.dtype))
        return self._scratch[shape]

    def _sl(self, q, off, u, v, w, s, box, out):
        # the room's air enters on forward passes only; a reverse pass (s < 0) back-traces
        # downstream, where an open side is an outflow (zero gradient)
        advect_linear(
            q,
            off[0],
            off[1],
            off[2],
            u,
            v,
            w,
            s,
            box[0],
            box[1],
            box[2],
            self._rk2,
            out,
            box[3],
            box[4] if s > 0 else 0,
            box[5],
        )

    def _limit(self, q, off, u, v, w, s, box, candidate, fallback, out):
        limit_to_departure(
            q,
            off[0],
            off[1],
            off[2],
            u,
            v,
            w,
            s,
            box[0],
            box[1],
            box[2],
            self._rk2,
            candidate,
            fallback,
            self.revert,
            out,
            box[3],
            box[4],
        )

    def _run(self, grid, q, off, u, v, w, dt, out, inflow=None):
        opn = int(inflow is not None and grid.sides == "open")
        box = (
            float(grid.nx),
            float(grid.ny),
            float(grid.nz),
            periodic_mask(grid.codes),
            opn,
            float(inflow) if opn else 0.0,
        )
        self._step(q, off, u, v, w, float(dt) / grid.h, box, out)

    def advect_scalar(self, grid, q, u, v, w, dt, out, inflow=None) -> None:
        """out = cell-centred q carried by the face velocity (u, v, w) over dt; ``inflow``: the value
        air brings in through open sides (None: zero gradient)."""
        check_array("q", q, grid.shape)
        check_array("out", out, grid.shape, q, u, v, w)
        self._run(grid, q, OFF_C, u, v, w, dt, out, inflow)

    def advect_velocity(self, grid, u, v, w, dt, out_u, out_v, out_w, pressure=None, rho=1.0) -> None:
        """Self-advection of the MAC velocity, each component by the velocity at the start of the step,
        by ``advection.velocity``; ``pressure``, ``rho``: the previous step's p for the trapezoidal rule."""
        check_array("out_u", out_u, grid.shape_u, u, v, w)
        check_array("out_v", out_v, grid.shape_v, u, v, w)
        check_array("out_w", out_w, grid.shape_w, u, v, w)
        self._velocity.advect(grid, u, v, w, dt, out_u, out_v, out_w, pressure, rho)
