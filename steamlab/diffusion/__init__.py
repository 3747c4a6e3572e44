"""Diffusion of cell-centred scalars (kind ``diffusion``).

Interface::

    class Diffuser:
        def __init__(self, params, grid=None, dt=None, **context): ...
        def diffuse(self, grid, q, coeff, dt, out) -> SolveStats
            # out = q after dt of dq/dt = div(coeff grad q); coeff a float or a
            # cell-centred array (e.g. D_v = D_0 T); no flux through any boundary

Explicit and implicit schemes share this signature so that either drops in.
"""
