"""``advection=maccormack``: the modified MacCormack scheme of Selle et al. (2008)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from steamlab.advection.corrected import CorrectedScheme
from steamlab.core.registry import register


@dataclass
class MacCormackParams:
    name: str = "maccormack"
    backtrace: str = "rk2"
    velocity: str = "maccormack"  # the velocity's self-advection: semi_lagrangian | maccormack | bfecc
    velocity_pressure: str = "arrival"  # the pressure along the velocity's path: arrival | trapezoidal


@register("advection", "maccormack", MacCormackParams)
class MacCormack(CorrectedScheme):
    """phi^ = A(phi), phi_ = A^R(phi^), phi' = phi^ + (phi - phi_) / 2, second order in space and time.

    A is linear semi-Lagrangian over dt, A^R the same over -dt.  Where phi' leaves the
    range of the 8 samples of phi around the departure point, the value reverts to the
    first-order phi^ (Selle et al.'s clamp and fallback): no new extrema.
    """

    revert = 1

    def _step(self, q, off, u, v, w, s, box, out):
        fwd, back = self._buffers(q.shape)
        self._sl(q, off, u, v, w, s, box, fwd)
        self._sl(fwd, off, u, v, w, -s, box, back)
        # out = fwd + (q - back) / 2, without temporaries
        np.subtract(q, back, out=back)
        back *= 0.5
        back += fwd
        self._limit(q, off, u, v, w, s, box, back, fwd, out)
