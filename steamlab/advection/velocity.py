"""The velocity's self-advection, shared by every advection plugin (docs/numerics.md#velocity-advection).

``advection.velocity`` picks the scheme that carries each MAC component by the velocity of the
start of the step: ``semi_lagrangian``, ``maccormack`` or ``bfecc``, the plugins' own schemes
(one copy each).  ``advection.velocity_pressure`` says where along the path the pressure force
-grad p / rho acts:

- ``arrival``: u* = A(u^n), and the projection subtracts dt grad p^{n+1} / rho at the arrival
  point: the force's path integral by the rectangle rule at its end, first order in time even
  for an exact A (a steady Taylor-Green vortex of speed U and wavenumber k loses kinetic energy
  at the relative rate dt k^2 U^2 / 2 per unit time);
- ``trapezoidal``: u* = A(u^n - c G p^n) + c G p^n, c = dt / (2 rho), G the MAC gradient and p^n
  the previous step's pressure: half the force at the departure point (carried with the
  velocity), half at the arrival (the projection).  The added c G p^n is a gradient, so it does
  not change the projected velocity; it gives the projection back the full pressure for the
  next step.  Second order in time: the two-time-level semi-Lagrangian scheme (Staniforth and
  Cote 1991).  The first step (p = 0) is the arrival rule.

Positions and the scale c are in grid units (c G p is a velocity: dt / (2 rho h) times the face
difference of p).  Scratch arrays are allocated once per grid.
"""

from __future__ import annotations

import numpy as np

from steamlab.kernels.backtrace import OFF_U, OFF_V, OFF_W
from steamlab.kernels.mac import subtract_gradient_bc

VELOCITY_SCHEMES = ("semi_lagrangian", "maccormack", "bfecc")
VELOCITY_PRESSURES = ("arrival", "trapezoidal")


def check_velocity_params(params) -> None:
    """Refuse an ``advection.velocity`` or ``advection.velocity_pressure`` that is not one of the choices."""
    if params.velocity not in VELOCITY_SCHEMES:
        raise ValueError(
            f"advection.velocity={params.velocity!r} is not supported; allowed: {', '.join(VELOCITY_SCHEMES)}"
        )
    if params.velocity_pressure not in VELOCITY_PRESSURES:
        raise ValueError(
            f"advection.velocity_pressure={params.velocity_pressure!r} is not supported; "
            f"allowed: {', '.join(VELOCITY_PRESSURES)}"
        )


def _scheme(name: str, params, grid, dtype):
    """The plugin object of scheme ``name`` with the owner's back-trace (and interpolation); its
    scratch for the three face shapes allocated now.  Imported here: those modules import this one."""
    backtrace = getattr(params, "backtrace", "rk2")
    if name == "semi_lagrangian":
        from steamlab.advection.semi_lagrangian import SemiLagrangian, SemiLagrangianParams

        return SemiLagrangian(
            SemiLagrangianParams(interpolation=getattr(params, "interpolation", "linear"), backtrace=backtrace)
        )
    if name == "maccormack":
        from steamlab.advection.maccormack import MacCormack as cls
        from steamlab.advection.maccormack import MacCormackParams as pcls
    else:
        from steamlab.advection.bfecc import Bfecc as cls
        from steamlab.advection.bfecc import BfeccParams as pcls
    scheme = cls(pcls(backtrace=backtrace), dtype=dtype)
    if grid is not None:
        for shape in (grid.shape_u, grid.shape_v, grid.shape_w):
            scheme._buffers(shape)
    return scheme


def velocity_bytes(params, grid, itemsize: int, owner: str) -> int:
    """Bytes :class:`VelocityAdvection` holds for plugin ``owner``: the trapezoidal rule's shifted
    velocity, and the scratch of another scheme than the owner (two arrays per face shape for
    maccormack and bfecc)."""
    faces = grid.nfaces
    shifted = faces * itemsize if params.velocity_pressure == "trapezoidal" else 0
    other = 2 * faces * itemsize if params.velocity not in (owner, "semi_lagrangian") else 0
    return shifted + other


class VelocityAdvection:
    """Self-advection of the MAC velocity by ``advection.velocity``, the pressure by ``advection.velocity_pressure``.

    ``owner`` is the plugin: when it is the chosen scheme it advects the velocity itself.  Every
    scheme object has ``_run(grid, q, off, u, v, w, dt, out)``: q (samples at offsets ``off``)
    carried by the face velocity (u, v, w) over dt.
    """

    def __init__(self, owner, params, grid=None, dtype=np.float64, solids=None, **context) -> None:
        check_velocity_params(params)
        self.trapezoidal = params.velocity_pressure == "trapezoidal"
        if self.trapezoidal and solids is not None:
            raise ValueError(
                "advection.velocity_pressure=trapezoidal does not honour solid obstacles (scene.solids): "
                "the previous pressure's gradient would act across the solids' faces; use arrival"
            )
        own = getattr(type(owner), "plugin_name", None) == params.velocity
        self.scheme = owner if own else _scheme(params.velocity, params, grid, dtype)
        self.dtype = dtype
        self._shifted = None
        if self.trapezoidal and grid is not None:
            self._buffers(grid)

    def _buffers(self, grid):
        shapes = (grid.shape_u, grid.shape_v, grid.shape_w)
        if self._shifted is None or tuple(a.shape for a in self._shifted) != shapes:
            self._shifted = tuple(np.zeros(s, self.dtype) for s in shapes)
        return self._shifted

    def advect(self, grid, u, v, w, dt, out_u, out_v, out_w, pressure=None, rho=1.0) -> None:
        """(out_u, out_v, out_w) = the velocity carried by itself over dt; ``pressure`` (the previous
        step's p, mass / (length time^2)) and ``rho`` (mass / length^3) for the trapezoidal rule
        (without ``pressure`` it is the arrival rule)."""
        run = self.scheme._run
        if not (self.trapezoidal and pressure is not None):
            run(grid, u, OFF_U, u, v, w, dt, out_u)
            run(grid, v, OFF_V, u, v, w, dt, out_v)
            run(grid, w, OFF_W, u, v, w, dt, out_w)
            return
        tu, tv, tw = self._buffers(grid)
        tu[...] = u
        tv[...] = v
        tw[...] = w
        c = 0.5 * float(dt) / (float(rho) * grid.h)  # half the impulse dt grad p / rho, in face differences
        codes = grid.codes
        subtract_gradient_bc(tu, tv, tw, pressure, c, *codes)
        run(grid, tu, OFF_U, u, v, w, dt, out_u)
        run(grid, tv, OFF_V, u, v, w, dt, out_v)
        run(grid, tw, OFF_W, u, v, w, dt, out_w)
        subtract_gradient_bc(out_u, out_v, out_w, pressure, -c, *codes)
