"""The one preconditioned conjugate-gradient driver: every CG solve in steamlab runs :func:`pcg`.

Its users (pressure=iccg, mic0, mgpcg, masked_mic0; diffusion=implicit) supply only the
operator and the preconditioner, as jitted functions with their data in a tuple:

    apply(op, x, out, partial) -> x . (A x)          with out = A x
    residual(op, b, x, r, partial) -> ||r||^2        with r = b - A x
    precondition(pc, r, z, partial) -> r . z         with z = M^-1 r

(``partial``: the preallocated per-slab partial sums of :mod:`steamlab.kernels.mac`).  For
the box operator A = -h^2 lap_h of :mod:`steamlab.kernels.mac` the first two are
:func:`box_apply` and :func:`box_residual` with ``op = (bx, by, bt)``.

:func:`pcg` is ``inline="always"``: numba inlines it at IR level into each solver's own
jitted entry point, where the function arguments are that module's globals, i.e. constants
at compile time.  So every solver gets its own compiled CG loop with direct calls, cached
like any other kernel (a dispatcher passed at run time as an argument would make numba
compile the caller again in every process).
"""

from __future__ import annotations

import math

import numpy as np

from steamlab.kernels.jit import jit
from steamlab.kernels.mac import cg_direction, cg_update, copy_into, fill, laplacian_apply_bc, residual_bc

MAX_RESTARTS = 4  # restarts from the true residual allowed in one solve (``restart=True``)


@jit(inline="always")
def box_apply(op, x, out, partial):
    """``out = A x`` for the box operator, ``op = (bx, by, bt)``; returns x . (A x)."""
    bx, by, bt = op
    return laplacian_apply_bc(x, out, bx, by, bt, partial)


@jit(inline="always")
def box_residual(op, b, x, r, partial):
    """``r = b - A x`` for the box operator, ``op = (bx, by, bt)``; returns ||r||^2."""
    bx, by, bt = op
    return residual_bc(b, x, r, bx, by, bt, partial)


@jit(inline="always")
def start(residual, op, b, bb, x, r, partial, warm, keep_worse):
    """The squared residual an iteration starts from: with ``warm``, that of x (r = b - A x),
    unless it is worse than x = 0 (or not finite) and not ``keep_worse``; else x = 0, r = b
    and ``bb`` = ||b||^2."""
    rr = np.inf
    if warm:
        rr = residual(op, b, x, r, partial)
    if not warm or (not keep_worse and not (rr <= bb)):
        fill(x, 0.0)
        copy_into(b, r)
        rr = bb
    return rr


@jit(inline="always")
def pcg(apply, residual, op, precondition, pc, b, bb, x, r, z, s, q, partial, target, max_iter, warm, restart):
    """Solve A x = b in place by preconditioned CG; returns (iterations, rr), rr a squared residual norm.

    ``bb`` = ||b||^2 > 0; CG stops once ||r||^2 <= ``target`` or after ``max_iter``
    iterations, also (without an update) when the curvature s . A s is not positive or the
    residual is not a number.  ``r``, ``z``, ``s``, ``q`` are work arrays of x's shape.

    ``warm``: start from x (else from x = 0, r = b).  ``restart=True``: a warm start with a
    residual worse than x = 0 (or not finite) is dropped; after a pass the true residual
    b - A x is computed, and where the recursively updated one had drifted from it CG
    restarts from the true one (at most MAX_RESTARTS times); rr is the true residual.
    ``restart=False``: plain CG, one pass from the warm start whatever its residual; rr is
    the recursively updated residual.
    """
    rr = start(residual, op, b, bb, x, r, partial, warm, not restart)
    it = 0
    passes = 0
    max_passes = MAX_RESTARTS + 1 if restart else 1
    while rr > target and it < max_iter and passes < max_passes:
        passes += 1
        rz = precondition(pc, r, z, partial)
        copy_into(z, s)
        while it < max_iter:
            sq = apply(op, s, q, partial)
            if not (sq > 0.0):
                break
            alpha = rz / sq
            rr = cg_update(x, r, s, q, alpha, partial)
            it += 1
            if not (rr > target):
                break
            rz_new = precondition(pc, r, z, partial)
            cg_direction(s, z, rz_new / rz)
            rz = rz_new
        if restart:
            rr = residual(op, b, x, r, partial)
            if rr != rr:
                break
    return it, rr


@jit(inline="always")
def box_pcg(precondition, pc, b, bb, x, r, z, s, q, partial, tol, max_iter, warm, bx, by, bt):
    """:func:`pcg` with restarts on the box operator (boundary codes ``bx, by, bt``) to the relative
    residual ``tol``; returns (iterations, ||b - A x|| / ||b||), the true residual."""
    it, rr = pcg(
        box_apply,
        box_residual,
        (bx, by, bt),
        precondition,
        pc,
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
        True,
    )
    return it, math.sqrt(rr / bb)
