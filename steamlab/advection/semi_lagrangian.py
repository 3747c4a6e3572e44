"""Semi-Lagrangian advection (Stam 1999) on the MAC grid: ``advection=semi_lagrangian``.

Each sample of the advected quantity (a cell centre, or a u, v or w face) is traced
back along the air velocity over dt to its departure point, and the quantity is
interpolated there (trilinear, or the limited tricubic of Fedkiw, Stam & Jensen 2001).
Back-traces leaving the domain [0, nx h] x [0, ny h] x [0, nz h] are clipped at its
boundary (MODEL: inflow takes the boundary value).  The kernels work in grid units
(positions divided by h) so that dt = 0 or zero velocity lands exactly on the samples
and copies the input bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from steamlab.advection.velocity import VelocityAdvection, velocity_bytes
from steamlab.core.protocols import EVERY_BOX
from steamlab.core.registry import register
from steamlab.kernels.backtrace import OFF_C as _OFF_C
from steamlab.kernels.backtrace import advect_cubic as _advect_cubic
from steamlab.kernels.backtrace import advect_linear as _advect_linear
from steamlab.kernels.interp import periodic_mask

INTERPOLATIONS = ("linear", "monotone_cubic")
BACKTRACES = ("euler", "rk2")


@dataclass
class SemiLagrangianParams:
    name: str = "semi_lagrangian"
    interpolation: str = "linear"
    backtrace: str = "rk2"
    velocity: str = "semi_lagrangian"  # the velocity's self-advection: semi_lagrangian | maccormack | bfecc
    velocity_pressure: str = "arrival"  # the pressure along the velocity's path: arrival | trapezoidal


def check_array(name: str, a: np.ndarray, shape: tuple[int, int, int], *inputs: np.ndarray) -> None:
    """Refuse an array ``a`` (called ``name``) of another shape than ``shape`` or sharing memory with an input."""
    if a.shape != shape:
        raise ValueError(f"advection: {name} has shape {a.shape}, expected {shape}")
    if any(np.may_share_memory(a, b) for b in inputs):
        raise ValueError(f"advection: {name} must not alias an input")


@register("advection", "semi_lagrangian", SemiLagrangianParams)
class SemiLagrangian:
    """Semi-Lagrangian back-tracing; interpolation linear | monotone_cubic, backtrace euler | rk2.

    The departure point of a sample at x is x - dt U(x) (euler) or x - dt U(x - dt U(x) / 2)
    (rk2, midpoint), U the trilinear air velocity; it is clipped to the domain box, or
    wrapped across periodic sides.  Both interpolations are bounded by the input's
    extrema (no new extrema).  The velocity goes by ``velocity`` and ``velocity_pressure``
    (:mod:`steamlab.advection.velocity`).
    """

    CAPABILITIES = EVERY_BOX

    @classmethod
    def memory_bytes(cls, params, grid, itemsize: int, **context) -> int:
        """No scratch of its own; the velocity's (admission control)."""
        return velocity_bytes(params, grid, itemsize, "semi_lagrangian")

    def __init__(self, params: SemiLagrangianParams, **context) -> None:
        if params.interpolation not in INTERPOLATIONS:
            raise ValueError(
                f"advection.interpolation={params.interpolation!r} is not supported; "
                f"allowed: {', '.join(INTERPOLATIONS)}"
            )
        if params.backtrace not in BACKTRACES:
            raise ValueError(
                f"advection.backtrace={params.backtrace!r} is not supported; allowed: {', '.join(BACKTRACES)}"
            )
        self.params = params
        self._kernel = _advect_cubic if params.interpolation == "monotone_cubic" else _advect_linear
        self._rk2 = int(params.backtrace == "rk2")
        self._velocity = VelocityAdvection(self, params, **context)
        self.uses_pressure = self._velocity.trapezoidal  # the stepper then passes the previous pressure

    def _run(self, grid, q, off, u, v, w, dt, out, inflow=None) -> None:
        opn = int(inflow is not None and grid.sides == "open")
        self._kernel(
            q,
            off[0],
            off[1],
            off[2],
            u,
            v,
            w,
            float(dt) / grid.h,
            float(grid.nx),
            float(grid.ny),
            float(grid.nz),
            self._rk2,
            out,
            periodic_mask(grid.codes),
            opn,
            float(inflow) if opn else 0.0,
        )

    def _check_velocity(self, grid, u, v, w) -> None:
        check_array("u", u, grid.shape_u)
        check_array("v", v, grid.shape_v)
        check_array("w", w, grid.shape_w)

    def advect_scalar(self, grid, q, u, v, w, dt, out, inflow=None) -> None:
        """out = cell-centred q carried by the face velocity (u, v, w) over the time step dt;
        ``inflow``: the value air brings in through open sides (None: zero gradient)."""
        self._check_velocity(grid, u, v, w)
        check_array("q", q, grid.shape)
        check_array("out", out, grid.shape, q, u, v, w)
        self._run(grid, q, _OFF_C, u, v, w, dt, out, inflow)

    def advect_velocity(self, grid, u, v, w, dt, out_u, out_v, out_w, pressure=None, rho=1.0) -> None:
        """Self-advection of the MAC velocity over dt, each component from its own faces, by
        ``advection.velocity``; ``pressure``, ``rho``: the previous step's p for the trapezoidal rule."""
        self._check_velocity(grid, u, v, w)
        check_array("out_u", out_u, grid.shape_u, u, v, w)
        check_array("out_v", out_v, grid.shape_v, u, v, w)
        check_array("out_w", out_w, grid.shape_w, u, v, w)
        self._velocity.advect(grid, u, v, w, dt, out_u, out_v, out_w, pressure, rho)
