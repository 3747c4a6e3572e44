"""Droplet drag integrators (kind ``drag``).

Law (docs/model.md#drag-sign): dv_s/dt = -C_D |v_s - v|^(beta - 1) (v_s - v) + g,
with v the air velocity at the droplet.

Interface::

    class DragLaw:
        def __init__(self, params, dt=None, C_D=None, beta=None, **context): ...
        def update(self, droplets, grid, u, v, w, dt, C_D, beta, gravity) -> None
            # in place on droplets.vx, .vy, .vz [:droplets.n]; gravity a 3-vector (gx, gy, gz)

Both laws use one rate k = C_D |v_s - v|^(beta - 1), :func:`steamlab.drag.exponential.drag_rate`
(see :class:`steamlab.core.protocols.DragLaw`).
"""
