"""``diffusion=implicit``: theta-scheme diffusion (backward Euler or Crank–Nicolson), matrix-free PCG.

Solves (I - theta dt L) q_new = (I + (1 - theta) dt L) q + dt C for dq/dt =
div(D grad q), with L q + C the 7-point flux-form operator of the explicit scheme (face
coefficient the mean of the two nodes' D) and its boundary conditions
(:mod:`steamlab.diffusion.bc`: zero flux, Dirichlet values, periodic; C collects the
Dirichlet values, so L is linear and symmetric).  The system is symmetric positive
definite on the free nodes (fixed boundary nodes and periodic copies are set after the
solve); conjugate gradients with a Jacobi preconditioner (:func:`steamlab.kernels.krylov.pcg`)
solve it to a relative residual ``tol``, warm-started from q.  theta = 1 (backward Euler, default) is unconditionally
stable and keeps the maximum principle; theta = 1/2 (Crank–Nicolson) is second order in
time.  With zero-flux and periodic faces mass is conserved to the solver tolerance.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import prange

from steamlab.core.protocols import EVERY_BOX, SolveStats
from steamlab.core.registry import register
from steamlab.diffusion.bc import Boundary, RulesCache, apply_stencil, boundary_nodes, stencil
from steamlab.kernels.jit import jit
from steamlab.kernels.krylov import pcg
from steamlab.kernels.mac import dot


@dataclass
class ImplicitParams:
    name: str = "implicit"
    theta: float = 1.0  # 1: backward Euler, 0.5: Crank-Nicolson
    tol: float = 1e-10  # relative residual of the linear solve
    max_iter: int = 500


@jit(parallel=True)
def _precondition(r, diag, z):
    nz, ny, nx = r.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                z[k, j, i] = r[k, j, i] / diag[k, j, i]


@jit(inline="always")
def _system_apply(op, x, out, partial):
    """``out = A x`` on the free nodes, A = I - theta s L (``op``: see :func:`_cg`); returns x . A x."""
    c, s_lin, start, stop, other, gs, gc, diag, ap = op
    stencil(x, c, 0.0, True, s_lin, 0.0, start, stop, other, gs, gc, out, out, False)
    return dot(x, out, partial)


@jit(inline="always")
def _system_residual(op, b, x, r, partial):
    """``r = b - A x``; returns ||r||^2.  Also writes A's diagonal into ``diag``, the
    preconditioner's data (A changes with the coefficients at every call)."""
    c, s_lin, start, stop, other, gs, gc, diag, ap = op
    stencil(x, c, 0.0, True, s_lin, 0.0, start, stop, other, gs, gc, ap, diag, True)
    np.subtract(b, ap, r)
    return dot(r, r, partial)


@jit(inline="always")
def _jacobi_precondition(pc, r, z, partial):
    """``z = r / diag``; returns r . z."""
    _precondition(r, pc[0], z)
    return dot(r, z, partial)


@jit
def _cg(rhs, bb, out, r, z, p, ap, c, s_lin, start, stop, other, gs, gc, diag, partial, target, max_iter):
    """CG on A out = rhs from the warm start ``out`` (:func:`steamlab.kernels.krylov.pcg`, plain:
    one pass, the recursively updated residual); returns (iterations, ||r||^2)."""
    op = (c, s_lin, start, stop, other, gs, gc, diag, ap)
    return pcg(
        _system_apply,
        _system_residual,
        op,
        _jacobi_precondition,
        (diag,),
        rhs,
        bb,
        out,
        r,
        z,
        p,
        ap,
        partial,
        target,
        max_iter,
        True,
        False,
    )


def _target(tol: float, bnorm: float) -> float:
    """The largest ||r||^2 with sqrt(||r||^2) / bnorm <= tol as computed in floating point, so that
    CG's test ||r||^2 > target stops exactly where the relative residual first is <= tol."""
    t = (tol * bnorm) ** 2
    while t > 0.0 and math.sqrt(t) / bnorm > tol:
        t = math.nextafter(t, 0.0)
    while t < math.inf and math.sqrt(math.nextafter(t, math.inf)) / bnorm <= tol:
        t = math.nextafter(t, math.inf)
    return t


class _Work:
    """CG work arrays for one (shape, active region): entries outside the free nodes stay 0 (diag 1)."""

    def __init__(self, shape) -> None:
        self.coef, self.rhs, self.r, self.z, self.p, self.ap = (np.zeros(shape) for _ in range(6))
        self.diag = np.ones(shape)
        self.partial = np.zeros(shape[0])


@register("diffusion", "implicit", ImplicitParams)
class Implicit:
    """Theta-scheme diffusion solved by Jacobi-preconditioned CG; shares the explicit scheme's signature."""

    CAPABILITIES = EVERY_BOX

    @classmethod
    def memory_bytes(cls, params, grid, itemsize: int, viscous: bool = False, plates: bool = False, **context) -> int:
        """Seven float64 CG arrays per shape and active region: the scalars' (two when plates make
        T's and qv's regions differ) and, with viscosity, each face shape's (admission control)."""
        faces = grid.nfaces
        return 56 * (grid.ncells * (2 if plates else 1) + (faces if viscous else 0))

    def __init__(self, params: ImplicitParams, grid=None, dt=None, **context) -> None:
        if not 0.5 <= params.theta <= 1.0:
            raise ValueError(
                f"diffusion.theta={params.theta!r} is not allowed: 0.5 (Crank-Nicolson) to 1 "
                "(backward Euler); below 1/2 the scheme is only conditionally stable"
            )
        if not (params.tol > 0 and params.max_iter >= 1):
            raise ValueError(
                f"diffusion.tol must be > 0 and diffusion.max_iter >= 1, got {params.tol!r}, {params.max_iter!r}"
            )
        self.params = params
        self._rules = RulesCache()
        self._work = {}
        if grid is not None:
            self._get_work(self._rules.get(grid, None, "c", grid.shape))

    def _get_work(self, rules) -> _Work:
        key = (rules.shape, tuple(rules.start), tuple(rules.stop))
        w = self._work.get(key)
        if w is None:
            w = self._work[key] = _Work(rules.shape)
        return w

    def diffuse(self, grid, q, coeff, dt, out, bc: Boundary | None = None, loc: str = "c") -> SolveStats:
        """out = q after dt of dq/dt = div(coeff grad q); coeff a float or an array of q's shape (h^2/time).

        ``loc`` and ``bc`` as for ``diffusion=explicit``.
        """
        t0 = time.perf_counter()
        rules = self._rules.get(grid, bc, loc, q.shape)
        if out.shape != q.shape:
            raise ValueError(f"diffusion: q {q.shape} and out {out.shape} must have the same shape")
        wk = self._get_work(rules)
        if np.ndim(coeff) == 0:
            if float(coeff) < 0 or not math.isfinite(float(coeff)):
                raise ValueError(f"diffusion: the coefficient must be finite and >= 0, got {coeff!r}")
            if float(coeff) == 0.0 or dt == 0.0:
                out[...] = q
                return SolveStats(0, 0.0, True, time.perf_counter() - t0)
            wk.coef.fill(float(coeff))
            c = wk.coef
        else:
            if coeff.shape != q.shape:
                raise ValueError(f"diffusion: coeff {coeff.shape} must have q's shape {q.shape}")
            c = coeff
            if dt == 0.0:
                out[...] = q
                return SolveStats(0, 0.0, True, time.perf_counter() - t0)
        th = self.params.theta
        s = dt / grid.h**2
        apply_stencil(rules, q, c, (1.0 - th) * s, s, wk.rhs)  # rhs = (I + (1 - theta) s L) q + s C
        out[...] = q  # warm start
        bb = dot(wk.rhs, wk.rhs, wk.partial)
        bnorm = math.sqrt(bb)
        if bnorm == 0.0:
            out[...] = 0.0
            it, res = 0, 0.0
        else:
            it, rr = _cg(
                wk.rhs,
                bb,
                out,
                wk.r,
                wk.z,
                wk.p,
                wk.ap,
                c,
                -th * s,
                rules.start,
                rules.stop,
                rules.other,
                rules.gs,
                rules.gc,
                wk.diag,
                wk.partial,
                _target(float(self.params.tol), bnorm),
                int(self.params.max_iter),
            )
            it, res = int(it), math.sqrt(rr) / bnorm
        if rules.axis >= 0:
            boundary_nodes(out, rules.axis, rules.node_mode, rules.node_value)
        return SolveStats(it, res, res <= self.params.tol, time.perf_counter() - t0)
