"""Diffusion of cell-centred scalars and, for viscosity, of face velocities (kind ``diffusion``).

Interface (:class:`steamlab.core.protocols.Diffuser`)::

    class Diffuser:
        CAPABILITIES = Capabilities(sides=("wall", "periodic", "open"), tops=("open", "wall"))
        def __init__(self, params, grid=None, dt=None, **context): ...
        def check_dt(self, dt, d_max, h) -> None   # optional: refuse a dt the scheme cannot take
        def diffuse(self, grid, q, coeff, dt, out, bc=None, loc="c") -> SolveStats
            # out = q after dt of dq/dt = div(coeff grad q); coeff a float or an array of
            # q's shape (e.g. D_v = D_0 T); loc: where q lives, 'c' (cell centres) or
            # 'u', 'v', 'w' (faces); bc: a steamlab.diffusion.bc.Boundary, by default
            # Boundary.default(grid, loc): for a scalar no flux through walls, open sides,
            # the top and the bottom, wrapped across periodic sides; for a velocity
            # component the viscous conditions (no-slip walls and bottom, periodic wrap,
            # zero gradient at open sides and an open top)

Explicit and implicit schemes share this signature so that either drops in; the
boundary conditions (zero flux, Dirichlet values on the face, periodic) and their
meaning on cell and face arrays are in :mod:`steamlab.diffusion.bc`.
"""
