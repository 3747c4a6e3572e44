"""The single place where numba options are set.

``cache=True`` so a second run does not compile again; ``fastmath`` stays off so
that NaN and Inf propagate (the NaN guard relies on it) and results do not depend on
reassociation; ``parallel`` is per kernel.  Kernels that use ``prange`` only write
disjoint cells, so their results do not depend on the thread count.

``inline="always"`` (numba-IR inlining) is for the few tiny helpers in the
innermost loops (index clamping, trilinear weights): it makes those loops faster
but costs compile time steeply when it nests (inlining the whole velocity sampler
into the advection kernel took 28 s to compile for a 30% gain), so elsewhere LLVM
decides.
"""

from __future__ import annotations

import numba


def jit(fn=None, *, parallel: bool = False, inline: str = "never"):
    """``numba.njit`` with steamlab's options; use as ``@jit`` or ``@jit(parallel=True)``."""

    def wrap(f):
        return numba.njit(cache=True, fastmath=False, parallel=parallel, nogil=True, inline=inline)(f)

    if fn is not None:
        return wrap(fn)
    return wrap
