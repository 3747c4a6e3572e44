"""Explicit (forward Euler) diffusion: ``diffusion=explicit``.

dq/dt = div(D grad q) in flux form on the 7-point stencil: the flux through the face
between nodes a and b is D_f (q_b - q_a) / h, with D_f the arithmetic mean of the two
nodes' coefficients (or the float D).  The boundary conditions are a
:class:`steamlab.diffusion.bc.Boundary` (zero flux, Dirichlet value on the face, or
periodic per face) and the array's location ``loc`` ('c' cell centres, or the u, v, w
faces for viscosity); by default a scalar has zero flux through walls, open sides and
the top and wraps across periodic sides, so its total is conserved to round-off.
Forward Euler is stable (and keeps the maximum principle, the Dirichlet values
included) for dt <= dt_lim = h^2 / (S D_max), S the stencil's largest diagonal weight
(:attr:`steamlab.diffusion.bc.Rules.weight`, at least 6): 6 with zero-flux and periodic
faces; a Dirichlet face on a cell-centred axis (ghost = 2 value - interior) raises that
axis's 2 to 3 (4 for a one-cell axis between two), so up to 9 in a corner.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import prange

from steamlab.core.grid import PERIODIC
from steamlab.core.protocols import EVERY_BOX_AND_SOLIDS, SolveStats
from steamlab.core.registry import register
from steamlab.diffusion.bc import Boundary, Rules, RulesCache, apply_stencil, boundary_nodes
from steamlab.kernels.jit import jit


class DiffusionStabilityError(ValueError):
    """dt exceeds what forward Euler may take with the configured sub-stepping."""


@dataclass
class ExplicitParams:
    name: str = "explicit"
    substep: bool = True
    safety: float = 0.9
    max_substeps: int = 64


_ZERO_FLUX = None


def _step_const(q, d, lam, out):
    """One forward-Euler step of a cell array with a uniform coefficient d, zero flux on every face; lam = dt / h^2."""
    global _ZERO_FLUX
    if _ZERO_FLUX is None or _ZERO_FLUX.shape != q.shape:
        _ZERO_FLUX = Rules(Boundary(), "c", q.shape)
    apply_stencil(_ZERO_FLUX, q, d, lam, lam, out)


@jit
def coeff_range(coeff):
    """(min, max) of a coefficient array, serially (deterministic); NaN if any entry is NaN."""
    nz, ny, nx = coeff.shape
    lo = math.inf
    hi = -math.inf
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                v = coeff[k, j, i]
                if v != v:
                    return math.nan, math.nan
                lo = min(lo, v)
                hi = max(hi, v)
    return lo, hi


@jit(inline="always")
def _flux(x, c, d, var, xc, cc, kn, jn, i_n):
    df = 0.5 * (cc + c[kn, jn, i_n]) if var else d
    return df * (x[kn, jn, i_n] - xc)


@jit(parallel=True)
def masked_step(x, c, d, var, lam, solid, fu, fv, fw, bx, by, out):
    """One forward-Euler step of a cell array around solids: the flux through an open face between two
    fluid cells (or across a periodic side) is D_f (x_nb - x), D_f the two cells' mean (``c`` if
    ``var``, else ``d``); every other face carries none; lam = dt / h^2."""
    nz, ny, nx = x.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                xc = x[k, j, i]
                if solid[k, j, i]:
                    out[k, j, i] = xc
                    continue
                cc = c[k, j, i] if var else d
                s = 0.0
                if i > 0:
                    if fu[k, j, i]:
                        s += _flux(x, c, d, var, xc, cc, k, j, i - 1)
                elif bx == PERIODIC and nx > 1 and fu[k, j, 0]:
                    s += _flux(x, c, d, var, xc, cc, k, j, nx - 1)
                if i < nx - 1:
                    if fu[k, j, i + 1]:
                        s += _flux(x, c, d, var, xc, cc, k, j, i + 1)
                elif bx == PERIODIC and nx > 1 and fu[k, j, nx]:
                    s += _flux(x, c, d, var, xc, cc, k, j, 0)
                if j > 0:
                    if fv[k, j, i]:
                        s += _flux(x, c, d, var, xc, cc, k, j - 1, i)
                elif by == PERIODIC and ny > 1 and fv[k, 0, i]:
                    s += _flux(x, c, d, var, xc, cc, k, ny - 1, i)
                if j < ny - 1:
                    if fv[k, j + 1, i]:
                        s += _flux(x, c, d, var, xc, cc, k, j + 1, i)
                elif by == PERIODIC and ny > 1 and fv[k, ny, i]:
                    s += _flux(x, c, d, var, xc, cc, k, 0, i)
                if k > 0 and fw[k, j, i]:
                    s += _flux(x, c, d, var, xc, cc, k - 1, j, i)
                if k < nz - 1 and fw[k + 1, j, i]:
                    s += _flux(x, c, d, var, xc, cc, k + 1, j, i)
                out[k, j, i] = xc + lam * s


def stability_limit(h: float, d_max: float, weight: float = 6.0) -> float:
    """Forward-Euler limit in 3-D, dt_lim = h^2 / (weight D_max) (inf for D_max = 0); weight 6 without
    Dirichlet faces (see :attr:`steamlab.diffusion.bc.Rules.weight`)."""
    return math.inf if d_max == 0.0 else h * h / (weight * d_max)


@register("diffusion", "explicit", ExplicitParams)
class Explicit:
    """Forward-Euler diffusion with automatic sub-stepping.

    Rule: with dt_lim = h^2 / (S D_max) (S = 6 unless a Dirichlet face raises it, see the
    module docstring), a step dt is split into n_sub = ceil(dt / (safety * dt_lim)) equal
    sub-steps (at least 1; a ratio within 1e-12 relative above an integer counts as that
    integer, against round-off).  If substep is False and n_sub > 1, or n_sub >
    max_substeps, ``diffuse`` raises DiffusionStabilityError (a ValueError) naming D_max,
    dt and dt_lim.  With safety <= 1 every sub-step is a convex combination of neighbours
    and boundary values: no new extrema.
    """

    CAPABILITIES = EVERY_BOX_AND_SOLIDS  # solids for scalars only: viscosity with solids is refused by the stepper

    @classmethod
    def memory_bytes(cls, params, grid, itemsize: int, viscous: bool = False, **context) -> int:
        """The scalars' scratch (float64 cells) and, with viscosity, one per face shape (admission control)."""
        faces = grid.nfaces
        return 8 * grid.ncells + (faces * itemsize if viscous else 0)

    def __init__(self, params: ExplicitParams, grid=None, dt=None, solids=None, **context) -> None:
        if not (0.0 < params.safety <= 1.0):
            raise ValueError(f"diffusion.safety must be in (0, 1], got {params.safety!r}")
        if int(params.max_substeps) != params.max_substeps or params.max_substeps < 1:
            raise ValueError(f"diffusion.max_substeps must be a positive integer, got {params.max_substeps!r}")
        self.params = params
        self._scratch = {}
        if grid is not None:
            self._scratch[grid.shape] = grid.zeros("c")
        self._rules = RulesCache()
        self.solids = solids
        self._grid = grid

    def substeps(self, dt: float, d_max: float, h: float, weight: float = 6.0) -> int:
        """Number of sub-steps for dt by the rule above; raises DiffusionStabilityError."""
        dt_lim = stability_limit(h, d_max, weight)
        p = self.params
        n_sub = max(1, math.ceil(dt / (p.safety * dt_lim) * (1.0 - 1e-12)))
        S = f"{weight:g}"
        if n_sub > 1 and not p.substep:
            raise DiffusionStabilityError(
                f"diffusion=explicit: dt={dt:.6g} exceeds the forward-Euler limit safety*dt_lim = "
                f"{p.safety:g}*{dt_lim:.6g} (dt_lim = h^2/({S} D_max), D_max={d_max:.6g}, h={h:.6g}); "
                f"set diffusion.substep=true (would take {n_sub} sub-steps) or use a smaller run.dt "
                f"(<= {p.safety * dt_lim:.6g})"
            )
        if n_sub > p.max_substeps:
            raise DiffusionStabilityError(
                f"diffusion=explicit: dt={dt:.6g} needs {n_sub} sub-steps of the forward-Euler limit "
                f"safety*dt_lim = {p.safety:g}*{dt_lim:.6g} (dt_lim = h^2/({S} D_max), D_max={d_max:.6g}, "
                f"h={h:.6g}), more than diffusion.max_substeps={p.max_substeps}; use a smaller run.dt "
                f"or raise diffusion.max_substeps"
            )
        return n_sub

    def check_dt(self, dt: float, d_max: float, h: float, bc: Boundary | None = None) -> None:
        """Raise DiffusionStabilityError now if a step of dt with coefficients up to d_max would
        (the build-time check of :meth:`steamlab.core.stepper.Stepper.check`); ``bc``: the cell
        array's conditions when not the default (Dirichlet plates raise the stencil weight)."""
        if dt > 0.0 and d_max > 0.0:
            weight = 6.0
            if bc is not None and self._grid is not None:
                weight = max(6.0, self._rules.get(self._grid, bc, "c", self._grid.shape).weight)
            self.substeps(dt, d_max, h, weight)

    def _buffer(self, q: np.ndarray) -> np.ndarray:
        b = self._scratch.get(q.shape)
        if b is None or b.dtype != q.dtype:
            b = self._scratch[q.shape] = np.empty_like(q)
        return b

    def diffuse(self, grid, q, coeff, dt, out, bc: Boundary | None = None, loc: str = "c") -> SolveStats:
        """out = q after dt of dq/dt = div(coeff grad q) (coeff a float or an array of q's shape, length^2/time).

        ``loc``: where q lives ('c', 'u', 'v', 'w'); ``bc``: its boundary conditions, by default
        :meth:`Boundary.default` (zero-flux scalars; no-slip viscous velocity).
        """
        t0 = time.perf_counter()
        if self.solids is not None and (loc != "c" or bc is not None):
            raise ValueError(
                "diffusion=explicit around solids diffuses cell-centred scalars with their zero-flux "
                f"walls only; got loc={loc!r}, bc={bc!r} (viscosity with solids is not supported)"
            )
        rules = self._rules.get(grid, bc, loc, q.shape)
        if out.shape != q.shape:
            raise ValueError(f"diffusion: q {q.shape} and out {out.shape} must have the same shape")
        if np.may_share_memory(q, out):
            raise ValueError("diffusion: out must not alias q")
        dt = float(dt)
        if not (dt >= 0.0 and math.isfinite(dt)):
            raise ValueError(f"diffusion: dt must be finite and >= 0, got {dt!r}")
        scalar = np.ndim(coeff) == 0
        if scalar:
            d_min = d_max = float(coeff)
        else:
            if coeff.shape != q.shape:
                raise ValueError(f"diffusion: coeff {coeff.shape} must have q's shape {q.shape}")
            d_min, d_max = coeff_range(coeff)
        if not (d_min >= 0.0 and math.isfinite(d_max)):
            raise ValueError(f"diffusion: the coefficient must be finite and >= 0, got range [{d_min}, {d_max}]")
        if dt == 0.0 or d_max == 0.0:
            np.copyto(out, q)
            return SolveStats(iterations=0, residual=0.0, converged=True, seconds=time.perf_counter() - t0)
        h = grid.h
        n_sub = self.substeps(dt, d_max, h, max(6.0, rules.weight))
        lam = (dt / n_sub) / (h * h)
        scratch = self._buffer(q) if n_sub > 1 else None
        src = q
        masked = self.solids is not None
        if masked:
            sol = self.solids
            c_arr = q if scalar else coeff
        for s in range(n_sub):
            # ping-pong so that the last sub-step writes into out
            dst = out if (n_sub - 1 - s) % 2 == 0 else scratch
            if masked:
                masked_step(
                    src,
                    c_arr,
                    d_max,
                    not scalar,
                    lam,
                    sol.cell,
                    sol.fu,
                    sol.fv,
                    sol.fw,
                    grid.codes[0],
                    grid.codes[1],
                    dst,
                )
            else:
                apply_stencil(rules, src, coeff, lam, lam, dst)
            src = dst
        if rules.axis >= 0:
            boundary_nodes(out, rules.axis, rules.node_mode, rules.node_value)
        return SolveStats(iterations=n_sub, residual=0.0, converged=True, seconds=time.perf_counter() - t0)
