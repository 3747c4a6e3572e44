"""Pressure projection (kind ``pressure``).

Interface::

    class PressureSolver:
        def __init__(self, params, grid=None, **context): ...
        def project(self, grid, u, v, w, dt, rho, p) -> SolveStats
            # in place: solve lap p = (rho/dt) div u* with dp/dn = 0 at walls and p = 0
            # above the open top, then u -= (dt/rho) grad p; p holds the pressure

SolveStats.iterations and .residual (relative: ||b - A p|| / ||b||) go to the diagnostics.
"""
