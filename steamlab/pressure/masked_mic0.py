"""``pressure=masked_mic0``: the projection around solid obstacles, by modified-IC(0)-preconditioned CG.

(Its old name ``masked_iccg`` still selects it: an alias in the registry and
``conf/pressure/masked_iccg.yaml``.)

CG on the matrix of the open faces (:mod:`steamlab.pressure.masked`: walls, periodic and open
sides, the open top and any solid cells as one rule), preconditioned by modified IC(0)
(``tau``, Bridson 2008; tau = 0: IC(0)) built on A without the periodic wrap-around couplings
(still SPD).  The factorisation and its two triangular solves are serial sweeps, so the
solve costs about a CG iteration of serial work per iteration, and the iterations grow
with the grid; ``pressure=masked_mgpcg`` solves the same system with a multigrid
preconditioner.  Without solids it is the same projection as ``iccg`` (a test checks they
agree), only slower.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from steamlab.core.grid import MacGrid
from steamlab.core.registry import alias, register
from steamlab.kernels.jit import jit
from steamlab.kernels.krylov import pcg
from steamlab.kernels.mac import dot
from steamlab.physics.solids import Solids
from steamlab.pressure import check_solver_params
from steamlab.pressure.masked import MaskedProjection, MaskedWorkspace, masked_apply, masked_residual


@jit
def ic0_factor(fu, fv, fw, diag, inv_e, tau):
    """1 / E of modified IC(0) on A without the wrap-around couplings (Bridson 2008): with n the
    lower open neighbours of c, E_c = A_cc - sum_n 1 / E_n - tau sum_n (open upper couplings of n
    other than c) / E_n; tau = 0 is plain IC(0).  A pivot below a quarter of A_cc is replaced by A_cc."""
    nz, ny, nx = diag.shape
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                d = diag[k, j, i]
                lower = 0.0
                if i > 0 and fu[k, j, i]:
                    o = (fv[k, j + 1, i - 1] if j < ny - 1 else 0) + (fw[k + 1, j, i - 1] if k < nz - 1 else 0)
                    lower += inv_e[k, j, i - 1] * (1.0 + tau * o)
                if j > 0 and fv[k, j, i]:
                    o = (fu[k, j - 1, i + 1] if i < nx - 1 else 0) + (fw[k + 1, j - 1, i] if k < nz - 1 else 0)
                    lower += inv_e[k, j - 1, i] * (1.0 + tau * o)
                if k > 0 and fw[k, j, i]:
                    o = (fu[k - 1, j, i + 1] if i < nx - 1 else 0) + (fv[k - 1, j + 1, i] if j < ny - 1 else 0)
                    lower += inv_e[k - 1, j, i] * (1.0 + tau * o)
                e = d - lower
                if e < 0.25 * d:
                    e = d
                inv_e[k, j, i] = 1.0 / e


@jit
def ic0_apply(fu, fv, fw, inv_e, r, z):
    """z = M^-1 r, M = (E + L) E^-1 (E + L^T): forward then backward substitution."""
    nz, ny, nx = r.shape
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                s = r[k, j, i]
                if i > 0 and fu[k, j, i]:
                    s += z[k, j, i - 1]
                if j > 0 and fv[k, j, i]:
                    s += z[k, j - 1, i]
                if k > 0 and fw[k, j, i]:
                    s += z[k - 1, j, i]
                z[k, j, i] = s * inv_e[k, j, i]
    for k in range(nz - 1, -1, -1):
        for j in range(ny - 1, -1, -1):
            for i in range(nx - 1, -1, -1):
                s = 0.0
                if i < nx - 1 and fu[k, j, i + 1]:
                    s += z[k, j, i + 1]
                if j < ny - 1 and fv[k, j + 1, i]:
                    s += z[k, j + 1, i]
                if k < nz - 1 and fw[k + 1, j, i]:
                    s += z[k + 1, j, i]
                z[k, j, i] += s * inv_e[k, j, i]


@jit(inline="always")
def masked_precondition(pc, r, z, partial):
    """``z = M^-1 r`` for :func:`steamlab.kernels.krylov.pcg`, ``pc = (fu, fv, fw, inv_e)``; returns r . z."""
    fu, fv, fw, inv_e = pc
    ic0_apply(fu, fv, fw, inv_e, r, z)
    return dot(r, z, partial)


@jit
def masked_pcg(b, bb, x, r, z, s, q, fu, fv, fw, diag, plain, inv_e, bx, by, partial, tol, max_iter, warm):
    """Solve A x = b to ||b - A x|| <= tol ||b|| by plain CG (one pass, no restart; the reported
    residual is the recursively updated one); returns (iterations, relative residual)."""
    it, rr = pcg(
        masked_apply,
        masked_residual,
        (fu, fv, fw, diag, plain, bx, by),
        masked_precondition,
        (fu, fv, fw, inv_e),
        b,
        bb,
        x,
        r,
        z,
        s,
        q,
        partial,
        tol * tol * bb,
        max_iter,
        warm,
        False,
    )
    return it, math.sqrt(rr / bb)


class Mic0Workspace(MaskedWorkspace):
    """The masked matrix and CG vectors (:class:`steamlab.pressure.masked.MaskedWorkspace`) and
    the modified IC(0) factor's 1 / E."""

    def __init__(self, grid: MacGrid, solids: Solids | None, tau: float):
        super().__init__(grid, solids)
        self.inv_e = np.zeros(grid.shape)
        ic0_factor(self.sol.fu, self.sol.fv, self.sol.fw, self.diag, self.inv_e, float(tau))


@dataclass
class MaskedMic0Params:
    """``tol``: relative residual ||b - A p|| / ||b||; ``max_iter``: CG iteration cap;
    ``warm_start``: start from the previous pressure; ``extrapolate``: from 2 p^n - p^(n-1)
    instead (docs/numerics.md#warm-start)."""

    name: str = "masked_mic0"
    tol: float = 1e-6
    max_iter: int = 2000
    warm_start: bool = True
    extrapolate: bool = True
    tau: float = 0.97  # modified IC(0) (Bridson 2008): about half the iterations of plain IC(0), tau = 0


@alias("pressure", "masked_iccg")
@register("pressure", "masked_mic0", MaskedMic0Params)
class MaskedMic0(MaskedProjection):
    """Modified-IC(0) CG on the matrix of the open faces: the projection that honours solid obstacles."""

    WORK_CELLS = 10  # the masked workspace's 9 and inv_e

    def check_params(self, params) -> None:
        check_solver_params(params.tol, params.max_iter)
        if not 0.0 <= params.tau <= 1.0:
            raise ValueError(
                f"pressure.tau={params.tau!r} is not allowed: the MIC(0) modification in [0, 1] (0: IC(0))"
            )

    def make_workspace(self, grid: MacGrid) -> Mic0Workspace:
        return Mic0Workspace(grid, self.solids, self.params.tau)

    def solve(self, ws: Mic0Workspace, x, bb: float) -> tuple[int, float]:
        pr = self.params
        sol = ws.sol
        return masked_pcg(
            ws.b,
            bb,
            x,
            ws.r,
            ws.z,
            ws.s,
            ws.q,
            sol.fu,
            sol.fv,
            sol.fw,
            ws.diag,
            ws.plain,
            ws.inv_e,
            ws.bx,
            ws.by,
            ws.partial,
            float(pr.tol),
            int(pr.max_iter),
            bool(pr.warm_start),
        )
