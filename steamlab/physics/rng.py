"""Counter-based random numbers: a draw is a pure function of (seed, step, cell, k).

Each argument is folded in with the splitmix64 finaliser (Steele, Lea, Flood 2014), a
bijective 64-bit mixer with full avalanche, so draws need no state, are the same for
any thread count or visiting order, and can be recomputed for checking.  Arguments
are non-negative integers below 2**63.
"""

from __future__ import annotations

import numpy as np

from steamlab.kernels.jit import jit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S11 = np.uint64(11)
_S27 = np.uint64(27)
_S30 = np.uint64(30)
_S31 = np.uint64(31)
_INV_2_53 = 1.0 / 9007199254740992.0


@jit
def mix64(z):
    """splitmix64 finaliser of the uint64 ``z`` (arithmetic wraps modulo 2**64)."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@jit
def hash4(seed, step, cell, k):
    """64-bit hash of the four integer counters."""
    h = mix64(np.uint64(seed) + _GOLDEN)
    h = mix64((h ^ np.uint64(step)) + _GOLDEN)
    h = mix64((h ^ np.uint64(cell)) + _GOLDEN)
    return mix64((h ^ np.uint64(k)) + _GOLDEN)


@jit
def uniform(seed, step, cell, k):
    """Uniform float in [0, 1) with 53 random bits, a pure function of (seed, step, cell, k)."""
    return float(hash4(seed, step, cell, k) >> _S11) * _INV_2_53
