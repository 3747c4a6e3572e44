"""Pressure projection (kind ``pressure``), and the projection frame every solver here shares.

Interface (:class:`steamlab.core.protocols.PressureSolver`)::

    class PressureSolver:
        def __init__(self, params, grid=None, **context): ...
        def project(self, grid, u, v, w, dt, rho, p) -> SolveStats
            # in place: solve lap p = (rho/dt) div u* with the grid's boundary kinds (dp/dn = 0
            # at walls, p = 0 in the ghost beyond an open side or top, periodic sides wrapping),
            # then u -= (dt/rho) grad p; p holds the pressure.  Only under scene.rho_reading=projection
            # the stepper passes solve_rho=1.0: lap p = (1/dt) div u* instead (docs/model.md#density)

SolveStats.iterations and .residual (relative: ||b - A p|| / ||b||) go to the diagnostics.

:class:`Projection` is the one shape of ``project()``: check the inputs; make the boundary
faces obey the boundary kinds; the right-hand side b = -(h rho / dt) (net face outflow of
u*) of A p = b (A = -h^2 lap_h, :mod:`steamlab.kernels.mac`), made solvable where A is
singular; the solve; ``u -= dt / (rho h) (face difference of p)``; the stats.  A solver
supplies its :meth:`Projection.solve` and its :class:`Workspace` (every array it needs
for one grid, allocated when the solver is built with a grid, again only for another
grid, never in a step), and overrides a hook where its problem differs (the solids'
faces, a region-wise constant).
"""

from __future__ import annotations

import math
import time

import numpy as np

from steamlab.core.grid import MacGrid
from steamlab.core.protocols import EVERY_BOX, SolveStats
from steamlab.kernels.mac import dot, enforce_boundaries, scaled_divergence, subtract_gradient_bc, subtract_mean


def check_solver_params(tol, max_iter) -> None:
    """Refuse a tolerance that is not a finite number > 0 or an iteration cap that is not an integer >= 1."""
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise ValueError(f"pressure.tol must be a finite number > 0 (a relative residual), got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"pressure.max_iter must be an integer >= 1, got {max_iter!r}")


def check_int(value, what: str, low: int = 1) -> None:
    """Refuse ``pressure.<what>`` unless it is an integer >= ``low``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"pressure.{what} must be an integer >= {low}, got {value!r}")


def extrapolates(params) -> bool:
    """Whether a solver with these parameters (a dataclass or a config node, or None) warm-starts
    from the extrapolated pressure 2 p^n - p^(n-1), for which the state keeps p^(n-1)
    (docs/numerics.md#warm-start); ``fft`` has neither key."""
    return bool(getattr(params, "warm_start", False) and getattr(params, "extrapolate", False))


def check_common(params) -> None:
    """tol and max_iter (:func:`check_solver_params`) and warm_start."""
    check_solver_params(params.tol, params.max_iter)
    if not isinstance(params.warm_start, (bool, np.bool_)):
        raise ValueError(f"pressure.warm_start must be true or false, got {params.warm_start!r}")


def check_projection(grid: MacGrid, u, v, w, dt: float, rho: float, p) -> None:
    """Refuse a non-finite or negative dt, a density rho <= 0 or arrays of the wrong shape, naming them."""
    if not (dt >= 0.0 and math.isfinite(dt)):
        raise ValueError(f"pressure projection needs a finite dt >= 0, got dt={dt!r}")
    if not (rho > 0.0 and math.isfinite(rho)):
        raise ValueError(f"pressure projection needs a finite density rho > 0, got rho={rho!r}")
    shapes = ((u, grid.shape_u, "u"), (v, grid.shape_v, "v"), (w, grid.shape_w, "w"), (p, grid.shape, "p"))
    for a, want, what in shapes:
        if a.shape != want:
            raise ValueError(f"pressure projection: {what} has shape {a.shape}, the grid needs {want}")


class Workspace:
    """The arrays every solver needs for one grid: the right-hand side ``b``, a float64
    pressure ``x`` (solved in when the caller's p is not float64 and C-contiguous) and the
    ``partial`` sums of the deterministic reductions.  A solver's workspace subclasses it."""

    def __init__(self, grid: MacGrid):
        self.grid = grid
        self.codes = grid.codes
        self.closed = grid.closed
        self.b = np.zeros(grid.shape)
        self.x = np.zeros(grid.shape)
        self.partial = np.zeros(grid.nz)


class Projection:
    """``project()`` around a solver's solve of A p = b (module docstring); handles every box kind.

    For a closed box (no open side, a wall top) A is singular with the constants as null
    space: b is projected onto mean zero (it has mean zero up to round-off anyway, since the
    net outflow of a closed box is zero) and the pressure is given mean zero.

    A subclass defines :meth:`make_workspace` and :meth:`solve`, and :meth:`check_params`
    for its parameters (raise ValueError naming ``pressure.<key>``).
    """

    CAPABILITIES = EVERY_BOX
    WORK_CELLS = 2  # float64 cell arrays of the workspace: b and x (a subclass adds its own)

    @classmethod
    def memory_bytes(cls, params, grid: MacGrid, itemsize: int, **context) -> int:
        """Bytes of the workspace for ``grid`` (admission control, :mod:`steamlab.core.memory`)."""
        return cls.WORK_CELLS * 8 * grid.ncells + 8 * grid.nz

    def __init__(self, params, grid: MacGrid | None = None, **context):
        self.check_params(params)
        self.params = params
        self._ws = self.make_workspace(grid) if grid is not None else None

    def check_params(self, params) -> None:
        """Refuse parameters the solver cannot take (none to check here)."""

    def make_workspace(self, grid: MacGrid) -> Workspace:  # pragma: no cover - abstract
        raise NotImplementedError

    def workspace(self, grid: MacGrid) -> Workspace:
        """The workspace for ``grid``: the one built with the solver unless the grid differs."""
        if self._ws is None or self._ws.grid != grid:
            self._ws = self.make_workspace(grid)
        return self._ws

    def solve(self, ws: Workspace, x, bb: float) -> tuple[int, float]:  # pragma: no cover - abstract
        """Solve A x = ``ws.b`` in place (x float64, C-contiguous; the warm start when the solver
        has one), ``bb`` = ||b||^2 > 0 and finite; returns (iterations, ||b - A x|| / ||b||)."""
        raise NotImplementedError

    # ---- the hooks, in the order project() calls them

    def rest(self, grid: MacGrid, u, v, w) -> None:
        """What a step of dt = 0 does to the velocity: nothing."""

    def boundaries(self, ws: Workspace, u, v, w) -> None:
        """Make the boundary faces obey the boundary kinds (walls and the bottom: zero normal velocity)."""
        enforce_boundaries(u, v, w, *ws.codes)

    def right_hand_side(self, ws: Workspace, u, v, w, scale: float) -> float:
        """``ws.b`` = scale * (net face outflow), made solvable (:meth:`solvable`); returns ||b||^2."""
        bb = scaled_divergence(u, v, w, scale, ws.b, ws.partial)
        return self.solvable(ws, bb)

    def solvable(self, ws: Workspace, bb: float) -> float:
        """A closed box's b projected onto mean zero (when ||b||^2 = ``bb`` is > 0 and finite);
        returns ||b||^2 of the b to solve with."""
        if ws.closed and bb > 0.0 and math.isfinite(bb):
            subtract_mean(ws.b, ws.partial)
            bb = self.squared_norm(ws, ws.b)
        return bb

    def squared_norm(self, ws: Workspace, a) -> float:
        """||a||^2, deterministic (:func:`steamlab.kernels.mac.dot`)."""
        return dot(a, a, ws.partial)

    def solve_into(self, ws: Workspace, p, bb: float) -> tuple[int, float, bool]:
        """:meth:`solve` with p as the solution (through ``ws.x`` unless p is float64 and
        C-contiguous), then :meth:`fix_constant`; returns (iterations, residual, converged)."""
        x = p if p.dtype == np.float64 and p.flags.c_contiguous else ws.x
        if x is not p:
            x[...] = p
        it, res = self.solve(ws, x, bb)
        self.fix_constant(ws, x)
        if x is not p:
            p[...] = x
        return int(it), float(res), float(res) <= self.params.tol

    def fix_constant(self, ws: Workspace, x) -> None:
        """A closed box's pressure gets mean zero."""
        if ws.closed:
            subtract_mean(x, ws.partial)

    def finish(self, ws: Workspace, u, v, w) -> None:
        """After the velocity update: nothing more."""

    def project(
        self, grid: MacGrid, u, v, w, dt: float, rho: float, p, *, solve_rho: float | None = None
    ) -> SolveStats:
        """Make (u, v, w) discretely divergence free in place; ``p`` receives the pressure.

        ``dt`` time step (time), ``rho`` air density (mass / length^3).  ``p`` is the warm
        start of an iterative solver when ``params.warm_start``.  dt == 0 changes nothing
        (:meth:`rest`); a zero divergence changes nothing apart from the boundary faces
        (made to obey the boundary kinds) and sets p = 0; both report 0 iterations.

        ``solve_rho``: the density of the Poisson equation when it is not ``rho``
        (docs/model.md#density: ``scene.rho_reading=projection`` solves as for rho = 1 and
        subtracts (dt / rho) grad p, which leaves (1 - 1/rho) of the divergence).
        """
        t0 = time.perf_counter()
        check_projection(grid, u, v, w, dt, rho, p)
        if dt == 0.0:
            self.rest(grid, u, v, w)
            return SolveStats(0, 0.0, True, time.perf_counter() - t0)
        ws = self.workspace(grid)
        self.boundaries(ws, u, v, w)
        bb = self.right_hand_side(ws, u, v, w, -grid.h * (rho if solve_rho is None else solve_rho) / dt)
        if bb == 0.0:
            p[...] = 0.0
            return SolveStats(0, 0.0, True, time.perf_counter() - t0)
        if not math.isfinite(bb):
            return SolveStats(0, math.nan, False, time.perf_counter() - t0)
        it, res, converged = self.solve_into(ws, p, bb)
        subtract_gradient_bc(u, v, w, p, dt / (rho * grid.h), *ws.codes)
        self.finish(ws, u, v, w)
        return SolveStats(it, res, converged, time.perf_counter() - t0)
