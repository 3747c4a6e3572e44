"""``diffusion=implicit``: theta-scheme diffusion (backward Euler or Crank–Nicolson), matrix-free PCG.

Solves (I - theta dt L) q_new = (I + (1 - theta) dt L) q for dq/dt = div(D grad q), with
L the 7-point flux-form operator of the explicit scheme (face coefficient the mean of
the two cells' D, no flux through any boundary).  The system is symmetric positive
definite; conjugate gradients with a Jacobi preconditioner solve it to a relative
residual ``tol``, warm-started from q.  theta = 1 (backward Euler, default) is
unconditionally stable and keeps the maximum principle; theta = 1/2 (Crank–Nicolson)
is second order in time.  Mass is conserved to the solver tolerance.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import prange

from ..kernels.jit import jit
from ..kernels.mac import cg_direction, cg_update, dot
from ..registry import register
from ..types import SolveStats


@dataclass
class ImplicitParams:
    name: str = "implicit"
    theta: float = 1.0  # 1: backward Euler, 0.5: Crank-Nicolson
    tol: float = 1e-10  # relative residual of the linear solve
    max_iter: int = 500


@jit(parallel=True)
def _apply(x, c, s, out, diag):
    """out = x - s * sum_f D_f (x_nb - x) (D_f the mean of the two cells' c); diag = 1 + s * sum_f D_f."""
    nz, ny, nx = x.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                xc = x[k, j, i]
                cc = c[k, j, i]
                acc = 0.0
                dsum = 0.0
                if i > 0:
                    d = 0.5 * (cc + c[k, j, i - 1])
                    acc += d * (x[k, j, i - 1] - xc)
                    dsum += d
                if i < nx - 1:
                    d = 0.5 * (cc + c[k, j, i + 1])
                    acc += d * (x[k, j, i + 1] - xc)
                    dsum += d
                if j > 0:
                    d = 0.5 * (cc + c[k, j - 1, i])
                    acc += d * (x[k, j - 1, i] - xc)
                    dsum += d
                if j < ny - 1:
                    d = 0.5 * (cc + c[k, j + 1, i])
                    acc += d * (x[k, j + 1, i] - xc)
                    dsum += d
                if k > 0:
                    d = 0.5 * (cc + c[k - 1, j, i])
                    acc += d * (x[k - 1, j, i] - xc)
                    dsum += d
                if k < nz - 1:
                    d = 0.5 * (cc + c[k + 1, j, i])
                    acc += d * (x[k + 1, j, i] - xc)
                    dsum += d
                out[k, j, i] = xc - s * acc
                diag[k, j, i] = 1.0 + s * dsum


@jit(parallel=True)
def _precondition(r, diag, z):
    nz, ny, nx = r.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                z[k, j, i] = r[k, j, i] / diag[k, j, i]


@register("diffusion", "implicit", ImplicitParams)
class Implicit:
    """Theta-scheme diffusion solved by Jacobi-preconditioned CG; shares the explicit scheme's signature."""

    def __init__(self, params: ImplicitParams, grid=None, dt=None, **context) -> None:
        if not 0.5 <= params.theta <= 1.0:
            raise ValueError(f"diffusion.theta={params.theta!r} is not allowed: 0.5 (Crank-Nicolson) to 1 "
                             "(backward Euler); below 1/2 the scheme is only conditionally stable")
        if not (params.tol > 0 and params.max_iter >= 1):
            raise ValueError(f"diffusion.tol must be > 0 and diffusion.max_iter >= 1, got {params.tol!r}, "
                             f"{params.max_iter!r}")
        self.params = params
        self._shape = None
        if grid is not None:
            self._alloc(grid.shape)

    def _alloc(self, shape) -> None:
        self._shape = shape
        self.coef, self.rhs, self.r, self.z, self.p, self.ap, self.diag = (np.zeros(shape) for _ in range(7))
        self.partial = np.zeros(shape[0])

    def diffuse(self, grid, q, coeff, dt, out) -> SolveStats:
        """out = q after dt of dq/dt = div(coeff grad q); coeff a float or a cell-centred array (h^2/time)."""
        t0 = time.perf_counter()
        if q.shape != grid.shape or out.shape != grid.shape:
            raise ValueError(f"diffusion: q {q.shape} and out {out.shape} must have the grid shape {grid.shape}")
        if self._shape != grid.shape:
            self._alloc(grid.shape)
        if np.ndim(coeff) == 0:
            if float(coeff) < 0 or not math.isfinite(float(coeff)):
                raise ValueError(f"diffusion: the coefficient must be finite and >= 0, got {coeff!r}")
            if float(coeff) == 0.0 or dt == 0.0:
                out[...] = q
                return SolveStats(0, 0.0, True, time.perf_counter() - t0)
            self.coef.fill(float(coeff))
            c = self.coef
        else:
            c = coeff
            if dt == 0.0:
                out[...] = q
                return SolveStats(0, 0.0, True, time.perf_counter() - t0)
        th = self.params.theta
        s = dt / grid.h ** 2
        _apply(q, c, -(1.0 - th) * s, self.rhs, self.diag)  # rhs = (I + (1 - theta) dt L) q
        out[...] = q  # warm start
        _apply(out, c, th * s, self.ap, self.diag)  # A out, and A's diagonal
        np.subtract(self.rhs, self.ap, out=self.r)
        bnorm = math.sqrt(dot(self.rhs, self.rhs, self.partial))
        if bnorm == 0.0:
            out[...] = 0.0
            return SolveStats(0, 0.0, True, time.perf_counter() - t0)
        _precondition(self.r, self.diag, self.z)
        self.p[...] = self.z
        rz = dot(self.r, self.z, self.partial)
        res = math.sqrt(dot(self.r, self.r, self.partial)) / bnorm
        it = 0
        while res > self.params.tol and it < self.params.max_iter:
            _apply(self.p, c, th * s, self.ap, self.diag)
            alpha = rz / dot(self.p, self.ap, self.partial)
            rr = cg_update(out, self.r, self.p, self.ap, alpha, self.partial)
            _precondition(self.r, self.diag, self.z)
            rz_new = dot(self.r, self.z, self.partial)
            cg_direction(self.p, self.z, rz_new / rz)
            rz = rz_new
            res = math.sqrt(rr) / bnorm
            it += 1
        return SolveStats(it, res, res <= self.params.tol, time.perf_counter() - t0)
