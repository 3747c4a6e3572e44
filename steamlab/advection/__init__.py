"""Advection schemes (kind ``advection``).

Interface (read-only inputs, explicit outputs, no allocation per call)::

    class Advector:
        def __init__(self, params, **context): ...
        def advect_scalar(self, grid, q, u, v, w, dt, out) -> None
            # out = q carried by the face velocity (u, v, w) over dt (cell-centred q)
        def advect_velocity(self, grid, u, v, w, dt, out_u, out_v, out_w) -> None
            # self-advection of the MAC velocity over dt

``out`` never aliases an input.  dt = 0 or zero velocity copies the input exactly.
"""
