"""``advection=bfecc``: back and forth error compensation and correction (Kim et al. 2005)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from steamlab.advection.corrected import CorrectedScheme
from steamlab.core.registry import register


@dataclass
class BfeccParams:
    name: str = "bfecc"
    backtrace: str = "rk2"
    velocity: str = "bfecc"  # the velocity's self-advection: semi_lagrangian | maccormack | bfecc
    velocity_pressure: str = "arrival"  # the pressure along the velocity's path: arrival | trapezoidal


@register("advection", "bfecc", BfeccParams)
class Bfecc(CorrectedScheme):
    """phi_bar = A(phi), phi_tilde = A^R(phi_bar), phi' = A(phi + (phi - phi_tilde) / 2): second order.

    The result is clamped to the range of the 8 samples of phi around the departure point
    (no new extrema).
    """

    revert = 0

    def _step(self, q, off, u, v, w, s, box, out):
        a, b = self._buffers(q.shape)
        self._sl(q, off, u, v, w, s, box, a)
        self._sl(a, off, u, v, w, -s, box, b)
        np.subtract(q, b, out=b)  # b = q + (q - b) / 2, without temporaries
        b *= 0.5
        b += q
        self._sl(b, off, u, v, w, s, box, a)
        self._limit(q, off, u, v, w, s, box, a, a, out)
