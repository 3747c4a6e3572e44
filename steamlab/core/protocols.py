"""The plugin kinds' typed interfaces, the capabilities a plugin declares, and small value types.

One :class:`typing.Protocol` per kind (:class:`Advector`, :class:`Diffuser`,
:class:`PressureSolver`, :class:`Noise`, :class:`DragLaw`, :class:`Renderer`) says what the
run calls on a plugin (steamlab.core.stepper, steamlab.records.outputs); a plugin does not
subclass it, it only has the methods (``isinstance(plugin, PressureSolver)`` checks that
they are there).  Every plugin is built as ``cls(params, **context)``: ``params`` its
parameter dataclass, ``context`` what the run knows (grid, dt, dtype, solids, seed, ...);
a plugin takes the keys it needs and ignores the rest.

What a plugin can handle is declared once, as the class attribute ``CAPABILITIES`` (a
:class:`Capabilities`), and read with :func:`capabilities`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable


@dataclass
class SolveStats:
    """What a solver reports each step: iterations, relative residual, converged, seconds."""

    iterations: int = 0
    residual: float = 0.0
    converged: bool = True
    seconds: float = 0.0


# ---------------------------------------------------------------- capabilities


@dataclass(frozen=True)
class Capabilities:
    """What a plugin handles: the grid's side kinds (``sides``: of wall, periodic, open) and top
    kinds (``tops``: of open, wall) it supports, whether it honours solid obstacles
    (``solids``; a run with scene.solids refuses the plugins that do not), and, for an
    advection scheme, whether it is in flux form and so conserves the advected quantity
    exactly (``conservative``; the stepper then measures the outflow exactly).  The defaults
    are what a plugin that declares nothing is taken to handle."""

    sides: tuple[str, ...] = ("wall",)
    tops: tuple[str, ...] = ("open",)
    solids: bool = False
    conservative: bool = False


ALL_SIDES = ("wall", "periodic", "open")
ALL_TOPS = ("open", "wall")
EVERY_BOX = Capabilities(sides=ALL_SIDES, tops=ALL_TOPS)  # every boundary kind of MacGrid, no solids
EVERY_BOX_AND_SOLIDS = Capabilities(sides=ALL_SIDES, tops=ALL_TOPS, solids=True)

_LEGACY = (("sides", "SIDES"), ("tops", "TOPS"), ("solids", "SOLIDS"), ("conservative", "CONSERVATIVE"))


def capabilities(plugin_or_class: Any) -> Capabilities:
    """The :class:`Capabilities` of a plugin (an instance or its class).

    Its class attribute ``CAPABILITIES``; failing that, the legacy class attributes ``SIDES``,
    ``TOPS``, ``SOLIDS`` and ``CONSERVATIVE`` (as third-party plugins declare them), each
    missing one taking the default of :class:`Capabilities`.
    """
    caps = getattr(plugin_or_class, "CAPABILITIES", None)
    if isinstance(caps, Capabilities):
        return caps
    default = Capabilities()
    values = {field: getattr(plugin_or_class, attr, getattr(default, field)) for field, attr in _LEGACY}
    return Capabilities(
        sides=tuple(values["sides"]),
        tops=tuple(values["tops"]),
        solids=bool(values["solids"]),
        conservative=bool(values["conservative"]),
    )


# ---------------------------------------------------------------- one interface per kind


@runtime_checkable
class Advector(Protocol):
    """Kind ``advection`` (steamlab/advection/__init__.py): read-only inputs, explicit outputs,
    ``out`` never aliases an input, nothing allocated per call."""

    params: Any

    def advect_scalar(self, grid, q, u, v, w, dt: float, out, inflow: float | None = None) -> None:
        """``out`` = the cell-centred ``q`` carried by the face velocity (u, v, w) over dt;
        ``inflow``: the value entering through open sides (None: zero gradient)."""

    def advect_velocity(self, grid, u, v, w, dt: float, out_u, out_v, out_w) -> None:
        """Self-advection of the MAC velocity over dt into (out_u, out_v, out_w).  A plugin whose
        attribute ``uses_pressure`` is true also takes ``pressure=`` (the previous step's p) and
        ``rho=`` (steamlab/advection/velocity.py)."""


@runtime_checkable
class Diffuser(Protocol):
    """Kind ``diffusion`` (steamlab/diffusion/__init__.py).  Optionally ``check_dt(dt, d_max, h)``,
    which the stepper calls before a run to refuse a dt the scheme cannot take."""

    params: Any

    def diffuse(self, grid, q, coeff, dt: float, out, bc=None, loc: str = "c") -> SolveStats:
        """``out`` = q after dt of dq/dt = div(coeff grad q); ``loc`` 'c', 'u', 'v' or 'w';
        ``bc`` a steamlab.diffusion.bc.Boundary (None: Boundary.default(grid, loc))."""


@runtime_checkable
class PressureSolver(Protocol):
    """Kind ``pressure`` (steamlab/pressure/__init__.py)."""

    params: Any

    def project(self, grid, u, v, w, dt: float, rho: float, p) -> SolveStats:
        """In place: make (u, v, w) discretely divergence free; ``p`` receives the pressure
        (and is the warm start of an iterative solver)."""


@runtime_checkable
class Noise(Protocol):
    """Kind ``noise`` (steamlab/noise/__init__.py).  Optionally ``time_dependent`` (default
    False): the emitter samples again every step only when it is true."""

    params: Any

    def sample(self, x, y, t: float, out) -> None:
        """``out`` = n(x, y, t) in [0, 1] at the positions x, y (2-D arrays, grid units)."""


@runtime_checkable
class DragLaw(Protocol):
    """Kind ``drag`` (steamlab/drag/__init__.py)."""

    params: Any

    def update(self, droplets, grid, u, v, w, dt: float, C_D: float, beta: float, gravity) -> None:
        """Advance the velocities of the first ``droplets.n`` droplets by dt in place;
        ``gravity`` = (gx, gy, gz)."""


@runtime_checkable
class Objective(Protocol):
    """Kind ``objective`` (steamlab/objective/__init__.py): built with the run, it scores it when it completes."""

    params: Any

    def check(self) -> None:
        """Raise ValueError, naming the key, if this run cannot be scored (before any step)."""

    def score(self, run_dir) -> dict:
        """``{"loss": float, "terms": {...}, ...}`` of the finished run in ``run_dir`` (lower is better)."""


@runtime_checkable
class Renderer(Protocol):
    """Kind ``render`` (steamlab/render/__init__.py): ``enabled`` False means the run writes no
    frames (render=none)."""

    params: Any
    enabled: bool

    def render(self, grid, steam, droplets=None):
        """The frame of the cell-centred steam density (and the droplets, if the renderer uses
        them) as a (height, width, 3) uint8 array, or None when nothing is drawn."""
