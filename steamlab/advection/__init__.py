"""Advection schemes (kind ``advection``).

Interface (:class:`steamlab.core.protocols.Advector`; read-only inputs, explicit outputs, no
allocation per call)::

    class Advector:
        def __init__(self, params, **context): ...
        def advect_scalar(self, grid, q, u, v, w, dt, out, inflow=None) -> None
            # out = q carried by the face velocity (u, v, w) over dt (cell-centred q);
            # inflow: the value entering through open sides (the stepper passes the
            # room's T_a and qv_ambient when grid.sides == "open"; None: zero gradient)
        def advect_velocity(self, grid, u, v, w, dt, out_u, out_v, out_w, pressure=None, rho=1.0) -> None
            # self-advection of the MAC velocity over dt; a plugin whose ``uses_pressure`` is true
            # gets the previous step's pressure and the density (advection.velocity_pressure, see
            # steamlab.advection.velocity); others are called without them

``out`` never aliases an input.  dt = 0 or zero velocity copies the input exactly.  A scheme
declares the boundary kinds it handles, whether it honours solids and whether it is in flux
form (exactly conservative) in its class attribute ``CAPABILITIES``
(:class:`steamlab.core.protocols.Capabilities`).
"""
