"""The water surface: the bottom cell layer holds fixed temperature and vapour.

docs/model.md#step-order and #bottom-noise: T_bottom(x, y) = T_base + a_T n(x, y) and
qv_bottom(x, y) = qv_base + a_v n(x, y), with n the emitter noise in [0, 1] (one
pattern for both: warmer patches of the surface are also the moister ones).  After
the scalar stage the layer is reset to these values; the vapour this adds is the
water the surface emitted that step (negative if the layer had gained vapour).  With solid
obstacles the surface is only the bottom cells of ``water`` (steamlab.physics.solids: a
cup's tea, a pool); the rest of the bottom layer is air over a dry floor.
"""

from __future__ import annotations

import numpy as np

from steamlab.core.grid import MacGrid
from steamlab.kernels.jit import jit


@jit
def _reset_layer(T, qv, T_fix, qv_fix, water, cell_volume):
    ny, nx = T_fix.shape
    added = 0.0
    for j in range(ny):
        for i in range(nx):
            if water[j, i] == 0:
                continue
            added += qv_fix[j, i] - qv[0, j, i]
            qv[0, j, i] = qv_fix[j, i]
            T[0, j, i] = T_fix[j, i]
    return added * cell_volume


class Emitter:
    """Fixed bottom values from the noise plugin, sampled at the cell centres in cell units;
    ``apply`` returns the vapour mass emitted."""

    def __init__(
        self,
        grid: MacGrid,
        noise,
        T_base: float,
        T_amp: float,
        qv_base: float,
        qv_amp: float,
        water: np.ndarray | None = None,
    ):
        if qv_base < 0 or qv_base + min(qv_amp, 0.0) < 0:
            raise ValueError(
                f"scene.qv_bottom + scene.qv_bottom_noise * n must stay >= 0 for n in [0, 1], "
                f"got qv_bottom={qv_base}, qv_bottom_noise={qv_amp}"
            )
        self.grid = grid
        self.noise = noise
        self.base = (float(T_base), float(qv_base))
        self.amp = (float(T_amp), float(qv_amp))
        # sampled in cell units, so a noise's scale is a number of cells whatever the cell size
        self.x, self.y = np.meshgrid(grid.centres("x") / grid.h, grid.centres("y") / grid.h)  # (ny, nx)
        self.n = np.zeros((grid.ny, grid.nx))
        self.T_fix = np.zeros((grid.ny, grid.nx))
        self.qv_fix = np.zeros((grid.ny, grid.nx))
        self.water = np.ones((grid.ny, grid.nx), np.uint8) if water is None else water
        self.time_dependent = bool(getattr(noise, "time_dependent", False))
        self.update(0.0)

    def update(self, t: float) -> None:
        self.noise.sample(self.x, self.y, t, self.n)
        np.multiply(self.n, self.amp[0], out=self.T_fix)
        self.T_fix += self.base[0]
        np.multiply(self.n, self.amp[1], out=self.qv_fix)
        self.qv_fix += self.base[1]

    def apply(self, state, t: float) -> float:
        if self.time_dependent:
            self.update(t)
        return _reset_layer(state.T, state.qv, self.T_fix, self.qv_fix, self.water, self.grid.cell_volume)
