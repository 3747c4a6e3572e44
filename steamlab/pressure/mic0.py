"""``pressure=mic0``: modified incomplete Cholesky (MIC(0)) preconditioned CG (Bridson 2008).

The same CG as ``pressure=iccg``; only the preconditioner's diagonal differs.  MIC(0)
adds back tau times the fill-in that IC(0) drops, so the factor keeps the row sums of A
(tau = 1), which removes most of IC(0)'s growth of iterations with the grid.  In the
LDL^T form used here, with unit off-diagonals,

    E_c = d_c - sum over lower neighbours l of (1 + tau m_l) / E_l,

m_l the number of l's other upper neighbours (+x, +y, +z) inside the grid; where E_c
falls below sigma d_c (sigma = 0.25) it is reset to d_c, a safeguard against a
near-singular factor.
"""

from __future__ import annotations

from dataclasses import dataclass

from steamlab.core.registry import register
from steamlab.kernels.jit import jit
from steamlab.kernels.mac import diagonal_cell_bc
from steamlab.pressure.iccg import IccgSolver


@dataclass
class Mic0Params:
    """``tol``: relative residual; ``max_iter``: CG cap; ``tau``: MIC blend (0: IC(0), 1: full MIC);
    ``warm_start``, ``extrapolate``: as for ``mgpcg``."""

    name: str = "mic0"
    tol: float = 1e-6
    max_iter: int = 1000
    warm_start: bool = True
    extrapolate: bool = True
    tau: float = 0.97


@jit
def mic0_factor(inv_e, tau, sigma, bx, by, bt):
    """Fill ``inv_e`` with 1 / E, the MIC(0) diagonal of A (boundary codes ``bx, by, bt``;
    periodic wrap-around couplings are left out of the factor, as in IC(0))."""
    nz, ny, nx = inv_e.shape
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                d = diagonal_cell_bc(i, j, k, nx, ny, nz, bx, by, bt)
                e = d
                if i > 0:
                    e -= (1.0 + tau * ((j < ny - 1) + (k < nz - 1))) * inv_e[k, j, i - 1]
                if j > 0:
                    e -= (1.0 + tau * ((i < nx - 1) + (k < nz - 1))) * inv_e[k, j - 1, i]
                if k > 0:
                    e -= (1.0 + tau * ((i < nx - 1) + (j < ny - 1))) * inv_e[k - 1, j, i]
                if e < sigma * d:
                    e = d
                inv_e[k, j, i] = 1.0 / e


@register("pressure", "mic0", Mic0Params)
class Mic0Solver(IccgSolver):
    """MIC(0)-preconditioned CG for the pressure projection (otherwise as pressure=iccg)."""

    def check_params(self, params) -> None:
        if not 0.0 <= params.tau <= 1.0:
            raise ValueError(f"pressure.tau={params.tau!r} is not allowed: a blend in [0, 1] (0 is IC(0))")
        super().check_params(params)

    def factor(self, inv_e, bx, by, bt) -> None:
        mic0_factor(inv_e, self.params.tau, 0.25, bx, by, bt)
