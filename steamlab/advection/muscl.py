"""``advection=muscl``: mass-conserving flux-form finite volumes for the scalars.

Cell-centred q is updated by the net flux through its faces, F = u_f q_f, with q_f
the upwind value of a MUSCL reconstruction limited by van Leer's limiter (no new
extrema in 1-D, TVD), integrated by SSP-RK2 (Heun).  Wall faces (the sides, the bottom and
a wall top) carry no flux, whatever velocity they are given; across a periodic side the
stencil wraps (the seam face's flux leaves one cell and enters the other); at an open side
or top the outflow takes the boundary cell's value and inflow brings the same value (zero
gradient, as the semi-Lagrangian clip does).  Sum(q) h^3
therefore changes only by what crosses open boundaries.  Stability needs a CFL number (sum over axes of |u| dt / h)
of at most ``cfl``; a larger step is split into n = ceil(CFL / cfl) equal sub-steps
(the rule), at most ``max_substeps``, else the step is refused with a message.
The velocity's self-advection is not conservative by nature of the MAC staggering;
this plugin hands it to ``velocity`` (linear semi-Lagrangian with the RK2 back-trace by
default; :mod:`steamlab.advection.velocity`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import prange

from steamlab.advection.semi_lagrangian import check_array
from steamlab.advection.velocity import VelocityAdvection, velocity_bytes
from steamlab.core.protocols import ALL_SIDES, ALL_TOPS, Capabilities
from steamlab.core.registry import register
from steamlab.kernels.jit import jit


@dataclass
class MusclParams:
    name: str = "muscl"
    cfl: float = 0.5  # sub-step CFL bound (sum over axes of |u| dt / h)
    max_substeps: int = 64
    velocity: str = "semi_lagrangian"  # the velocity's self-advection (RK2): semi_lagrangian | maccormack | bfecc
    velocity_pressure: str = "arrival"  # the pressure along the velocity's path: arrival | trapezoidal


@jit
def _vl(a, b):
    """van Leer's limited slope from the two one-sided differences."""
    if a * b <= 0.0:
        return 0.0
    return 2.0 * a * b / (a + b)


@jit
def _face(qm2, qm1, q0, q1, vel):
    """Upwind MUSCL value at the face between qm1 and q0 for the face velocity vel."""
    if vel > 0.0:
        return qm1 + 0.5 * _vl(qm1 - qm2, q0 - qm1)
    return q0 - 0.5 * _vl(q0 - qm1, q1 - q0)


@jit
def _ix(a, n, periodic):
    """Stencil index a wrapped (periodic) or clamped into [0, n - 1]."""
    if periodic:
        return a % n
    return min(max(a, 0), n - 1)


@jit(parallel=True)
def _fluxes(q, u, v, w, bx, by, bt, opn, inflow, fx, fy, fz):
    """Face fluxes (velocity x upwind-MUSCL face value) of q on every x, y and z face, each
    computed once; boundaries by kind (``bx``, ``by`` side codes, ``bt`` the top's): wall faces
    carry none, periodic stencils wrap, open faces take the boundary cell's value (or, with
    ``opn``, the ``inflow`` where air enters); the bottom and a wall top carry none; the open
    top takes the top cell's value both ways."""
    nz, ny, nx = q.shape
    px = bx == 1
    py = by == 1
    for k in prange(nz + 1):
        if k < nz:
            for j in range(ny):
                for f in range(nx + 1):
                    vel = u[k, j, f]
                    if 2 <= f <= nx - 2:
                        qf = _face(q[k, j, f - 2], q[k, j, f - 1], q[k, j, f], q[k, j, f + 1], vel)
                    elif 0 < f < nx or px:
                        qf = _face(
                            q[k, j, _ix(f - 2, nx, px)],
                            q[k, j, _ix(f - 1, nx, px)],
                            q[k, j, _ix(f, nx, px)],
                            q[k, j, _ix(f + 1, nx, px)],
                            vel,
                        )
                    elif bx == 2:
                        entering = (vel > 0.0) == (f == 0)
                        qf = inflow if (opn and entering) else (q[k, j, 0] if f == 0 else q[k, j, nx - 1])
                    else:
                        qf = 0.0
                        vel = 0.0
                    fx[k, j, f] = vel * qf
            for f in range(ny + 1):
                inner = 2 <= f <= ny - 2
                for i in range(nx):
                    vel = v[k, f, i]
                    if inner:
                        qf = _face(q[k, f - 2, i], q[k, f - 1, i], q[k, f, i], q[k, f + 1, i], vel)
                    elif 0 < f < ny or py:
                        qf = _face(
                            q[k, _ix(f - 2, ny, py), i],
                            q[k, _ix(f - 1, ny, py), i],
                            q[k, _ix(f, ny, py), i],
                            q[k, _ix(f + 1, ny, py), i],
                            vel,
                        )
                    elif by == 2:
                        entering = (vel > 0.0) == (f == 0)
                        qf = inflow if (opn and entering) else (q[k, 0, i] if f == 0 else q[k, ny - 1, i])
                    else:
                        qf = 0.0
                        vel = 0.0
                    fy[k, f, i] = vel * qf
        f = k  # z faces: the bottom and a wall top carry nothing; the open top takes the top cell's value
        for j in range(ny):
            for i in range(nx):
                vel = w[f, j, i]
                if f == 0 or (f == nz and bt == 0):
                    qf = 0.0
                    vel = 0.0
                elif f == nz:
                    qf = q[nz - 1, j, i]
                elif 2 <= f <= nz - 2:
                    qf = _face(q[f - 2, j, i], q[f - 1, j, i], q[f, j, i], q[f + 1, j, i], vel)
                else:
                    qf = _face(q[max(f - 2, 0), j, i], q[f - 1, j, i], q[f, j, i], q[min(f + 1, nz - 1), j, i], vel)
                fz[f, j, i] = vel * qf


# |q| below this is set to 0 by each stage: the limiter multiplies two differences, and
# the far edge of a plume decaying into dry air (qv -> 1e-160 and below) made those products
# subnormal, which made the whole advection of qv 2.7x slower (64^3: 6.4 ms against 2.4 ms).
# No physics lives at 1e-100 of a field of order 1; the mass so removed is below 1e-100 per cell.
TINY = 1e-100


@jit(parallel=True)
def _update(base, q, fx, fy, fz, inv_h, a, b, c, out):
    """out = (a base + b q) + c L(q), L(q) = -(net face outflow) / h from the face fluxes;
    values of magnitude below ``TINY`` become 0."""
    nz, ny, nx = q.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                net = ((((-fx[k, j, i] + fx[k, j, i + 1]) - fy[k, j, i]) + fy[k, j + 1, i]) - fz[k, j, i]) + fz[
                    k + 1, j, i
                ]
                val = (a * base[k, j, i] + b * q[k, j, i]) + c * (-net * inv_h)
                out[k, j, i] = val if not (-TINY < val < TINY) else 0.0


@jit(parallel=True)
def _cfl(u, v, w, dt_over_h, partial):
    """max over cells of (|u| + |v| + |w|) dt / h, the face speeds taken at their larger side
    (a maximum: the same for any thread count; NaN if any speed is NaN)."""
    nz, ny, nx = u.shape[0], u.shape[1], u.shape[2] - 1
    for k in prange(nz):
        m = 0.0
        for j in range(ny):
            for i in range(nx):
                s = (
                    max(abs(u[k, j, i]), abs(u[k, j, i + 1]))
                    + max(abs(v[k, j, i]), abs(v[k, j + 1, i]))
                    + max(abs(w[k, j, i]), abs(w[k + 1, j, i]))
                )
                if not (s <= m):
                    m = s
        partial[k] = m
    m = 0.0
    for k in range(nz):
        if not (partial[k] <= m):
            m = partial[k]
    return m * dt_over_h


@register("advection", "muscl", MusclParams)
class Muscl:
    """Conservative MUSCL / van Leer finite volumes with SSP-RK2 for scalars; sub-stepped to ``cfl``."""

    # flux form: a scalar's total changes only by what crosses the open boundaries (conservative:
    # the stepper's water budget then counts that outflow exactly), and with the solids' faces at
    # zero velocity (the masked projection) nothing crosses them (solids)
    CAPABILITIES = Capabilities(sides=ALL_SIDES, tops=ALL_TOPS, solids=True, conservative=True)

    @classmethod
    def memory_bytes(cls, params, grid, itemsize: int, **context) -> int:
        """The stage and flux arrays (two cell, three face shapes) and the velocity's (admission control)."""
        own = (2 * grid.ncells + grid.nfaces) * itemsize + 8 * grid.nz
        return own + velocity_bytes(params, grid, itemsize, "muscl")

    def __init__(self, params: MusclParams, grid=None, dtype=np.float64, **context) -> None:
        if not 0.0 < params.cfl <= 1.0:
            raise ValueError(f"advection.cfl={params.cfl!r} is not allowed: a sub-step CFL bound in (0, 1]")
        if params.max_substeps < 1:
            raise ValueError(f"advection.max_substeps must be >= 1, got {params.max_substeps!r}")
        self.params = params
        self._shape = None
        self.dtype = dtype
        if grid is not None:
            self._alloc(grid.shape)
        self._velocity = VelocityAdvection(self, params, grid=grid, dtype=dtype, **context)
        self.uses_pressure = self._velocity.trapezoidal  # the stepper then passes the previous pressure

    def _alloc(self, shape) -> None:
        self._shape = shape
        nz, ny, nx = shape
        dt = self.dtype
        self.q1, self.cur = (np.zeros(shape, dt) for _ in range(2))
        self.fx = np.zeros((nz, ny, nx + 1), dt)
        self.fy = np.zeros((nz, ny + 1, nx), dt)
        self.fz = np.zeros((nz + 1, ny, nx), dt)
        self.partial = np.zeros(shape[0])

    def substeps(self, grid, u, v, w, dt) -> int:
        """n = ceil(CFL / cfl) sub-steps (at least 1); refuses more than max_substeps."""
        if self._shape != grid.shape:
            self._alloc(grid.shape)
        c = _cfl(u, v, w, dt / grid.h, self.partial)
        if not math.isfinite(c):
            raise ValueError("advection=muscl: the velocity is not finite")
        n = max(1, math.ceil(c / self.params.cfl - 1e-12))
        if n > self.params.max_substeps:
            raise ValueError(
                f"advection=muscl: CFL {c:.3g} at dt={dt} needs {n} sub-steps of CFL "
                f"<= {self.params.cfl}, more than advection.max_substeps={self.params.max_substeps}; "
                "lower run.dt or raise advection.max_substeps"
            )
        return n

    def advect_scalar(self, grid, q, u, v, w, dt, out, inflow=None) -> None:
        """out = q after dt of dq/dt + div(u q) = 0 (conservative, sub-stepped); ``inflow``: the
        value air brings in through open sides (None: zero gradient)."""
        check_array("q", q, grid.shape)
        check_array("out", out, grid.shape, q, u, v, w)
        if self._shape != grid.shape:
            self._alloc(grid.shape)
        if dt == 0.0:
            out[...] = q
            return
        n = self.substeps(grid, u, v, w, dt)
        h = dt / n
        inv_h = 1.0 / grid.h
        bx, by, bt = grid.codes
        opn = inflow is not None and bx == 2
        inflow_v = float(inflow) if opn else 0.0
        src = q
        for m in range(n):  # SSP-RK2: q1 = q + h L(q); q_new = q/2 + (q1 + h L(q1))/2
            fx, fy, fz = self.fx, self.fy, self.fz
            _fluxes(src, u, v, w, bx, by, bt, opn, inflow_v, fx, fy, fz)
            _update(src, src, fx, fy, fz, inv_h, 1.0, 0.0, h, self.q1)
            dst = out if m == n - 1 else (self.cur if src is not self.cur else out)
            _fluxes(self.q1, u, v, w, bx, by, bt, opn, inflow_v, fx, fy, fz)
            _update(src, self.q1, fx, fy, fz, inv_h, 0.5, 0.5, 0.5 * h, dst)
            src = dst

    def advect_velocity(self, grid, u, v, w, dt, out_u, out_v, out_w, pressure=None, rho=1.0) -> None:
        """The staggered velocity by ``advection.velocity`` (RK2 back-trace; default linear
        semi-Lagrangian); ``pressure``, ``rho``: the previous step's p for the trapezoidal rule."""
        check_array("out_u", out_u, grid.shape_u, u, v, w)
        check_array("out_v", out_v, grid.shape_v, u, v, w)
        check_array("out_w", out_w, grid.shape_w, u, v, w)
        self._velocity.advect(grid, u, v, w, dt, out_u, out_v, out_w, pressure, rho)
