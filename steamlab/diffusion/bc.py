"""Boundary conditions for the diffusion plugins, and the one stencil kernel they share.

A :class:`Boundary` gives each of the six domain faces (x_lo, x_hi, y_lo, y_hi, z_lo,
z_hi; z_lo is the bottom) a kind and a value:

- ``neumann``: zero flux across the face (zero gradient); for scalars at walls and open
  sides, and for velocity at open sides and an open top;
- ``dirichlet``: the value on the boundary face is fixed (the face's ``value``);
- ``periodic``: the face is glued to the opposite one (both must be periodic).

What a kind means depends on where the array lives (``loc`` in 'c', 'u', 'v', 'w') and
on the axis.  On a *cell-centred axis* (every axis of a 'c' array, and the two
tangential axes of a face array) the boundary face lies half a cell outside the first
node: neumann takes ghost = interior, dirichlet ghost = 2 value - interior (second-order
value on the face), periodic ghost = the node on the far side.  On the *normal axis of a
face array* (x of 'u', y of 'v', z of 'w') the first and last nodes lie on the boundary
faces themselves: dirichlet holds that node at ``value`` (output and neighbour), neumann
leaves it free with no flux beyond it, periodic makes the last node a copy of the first
and wraps the others (the first node's lower neighbour is the second-to-last, as for the
grid's periodic faces).

:meth:`Boundary.scalar` derives a scalar's conditions from the grid's boundary kinds
(periodic sides wrap, walls and open sides and the top are zero-flux, the bottom is
zero-flux unless a plate value is given); :meth:`Boundary.velocity` the viscous ones
(a wall or the bottom: dirichlet 0, i.e. no-slip on the tangential components and zero
normal velocity on the normal one; periodic sides wrap; open sides and an open top
zero-gradient).  A wall may instead be free-slip (``walls``, the scene's ``scene.walls``:
``sides``, ``bottom``, ``top``, each ``no_slip`` or ``free_slip``): the component normal to
it stays dirichlet 0, the tangential ones become neumann, i.e. on their cell-centred axis
the ghost mirrors the interior (zero normal derivative, no shear stress) instead of
anti-mirroring it (zero value on the wall).  So :meth:`Boundary.velocity` depends on the
component (``loc``) once a wall is free-slip.

Every plugin turns a (Boundary, loc, shape) into :class:`Rules` once and caches them;
the kernel :func:`stencil` takes the rules' arrays, so nothing is allocated per step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import prange

from steamlab.core.grid import OPEN, PERIODIC, WALL
from steamlab.kernels.jit import jit

NEUMANN, DIRICHLET, PERIODIC_BC = "neumann", "dirichlet", "periodic"
KINDS = (NEUMANN, DIRICHLET, PERIODIC_BC)
NO_SLIP, FREE_SLIP = "no_slip", "free_slip"
WALL_CONDITIONS = (NO_SLIP, FREE_SLIP)  # scene.walls.{sides, bottom, top} (docs/model.md#boundaries)
WALL_KEYS = ("sides", "bottom", "top")
_WALL_KEY_OF_FACE = ("sides", "sides", "sides", "sides", "bottom", "top")
FACES = ("x_lo", "x_hi", "y_lo", "y_hi", "z_lo", "z_hi")
LOCS = ("c", "u", "v", "w")
_STAGGERED_AXIS = {"c": -1, "u": 2, "v": 1, "w": 0}  # array axis (z, y, x) = (0, 1, 2) normal to the faces
_FACE_OF_AXIS = {2: (0, 1), 1: (2, 3), 0: (4, 5)}  # array axis -> indices into FACES


@dataclass(frozen=True)
class Boundary:
    """Kinds and values of the six faces (x_lo, x_hi, y_lo, y_hi, z_lo, z_hi); see the module docstring."""

    kinds: tuple = (NEUMANN,) * 6
    values: tuple = (0.0,) * 6

    def __post_init__(self) -> None:
        kinds = tuple(self.kinds)
        values = tuple(float(v) for v in self.values)
        if len(kinds) != 6 or len(values) != 6:
            raise ValueError(f"Boundary needs six kinds and six values ({', '.join(FACES)}), got {kinds!r}, {values!r}")
        for f, k, v in zip(FACES, kinds, values):
            if k not in KINDS:
                raise ValueError(f"Boundary {f}={k!r} is not a kind; allowed: {', '.join(KINDS)}")
            if not math.isfinite(v):
                raise ValueError(f"Boundary {f} value must be finite, got {v!r}")
        for a in range(3):
            lo, hi = kinds[2 * a], kinds[2 * a + 1]
            if (lo == PERIODIC_BC) != (hi == PERIODIC_BC):
                raise ValueError(
                    f"Boundary {FACES[2 * a]}={lo} and {FACES[2 * a + 1]}={hi}: periodic faces come in opposite pairs"
                )
        object.__setattr__(self, "kinds", kinds)
        object.__setattr__(self, "values", values)

    def with_face(self, face: str, kind: str, value: float = 0.0) -> Boundary:
        """A copy with one face changed, e.g. ``bc.with_face('z_lo', 'dirichlet', 1.5)``."""
        n = FACES.index(face)
        kinds, values = list(self.kinds), list(self.values)
        kinds[n], values[n] = kind, float(value)
        return Boundary(tuple(kinds), tuple(values))

    @staticmethod
    def _sides(grid, wall_kind: str):
        bx, by, bt = grid.codes
        kind = {WALL: wall_kind, PERIODIC: PERIODIC_BC, OPEN: NEUMANN}
        return kind[bx], kind[by], kind[bt]

    @classmethod
    def scalar(cls, grid, bottom: float | None = None, top: float | None = None) -> Boundary:
        """A scalar's conditions on ``grid``: periodic sides wrap, every other face is zero-flux;
        ``bottom`` / ``top`` given: a Dirichlet plate holding that value on the bottom / top face."""
        sx, sy, _ = cls._sides(grid, NEUMANN)
        zlo = NEUMANN if bottom is None else DIRICHLET
        zhi = NEUMANN if top is None else DIRICHLET
        return cls(
            (sx, sx, sy, sy, zlo, zhi),
            (0.0, 0.0, 0.0, 0.0, 0.0 if bottom is None else bottom, 0.0 if top is None else top),
        )

    @classmethod
    def velocity(cls, grid, loc: str | None = None, walls=None) -> Boundary:
        """Viscous conditions of the component ``loc`` ('u', 'v', 'w'): walls and the bottom dirichlet 0
        (no-slip tangentially, zero normal velocity), periodic sides wrap, open sides and an open top
        zero-gradient.  ``walls`` (a mapping or an object with ``sides``, ``bottom``, ``top``, each
        ``no_slip`` (default) or ``free_slip``) makes a wall free-slip: there the tangential components
        are neumann (mirrored ghost) and the normal one stays dirichlet 0.  Without a free-slip wall the
        conditions are the same for u, v and w, and ``loc`` may be left out."""
        sx, sy, st = cls._sides(grid, DIRICHLET)
        kinds = [sx, sx, sy, sy, DIRICHLET, st]
        slip = wall_conditions(walls)
        if any(c == FREE_SLIP for c in slip.values()):
            if loc not in ("u", "v", "w"):
                raise ValueError(f"Boundary.velocity: free-slip walls need loc 'u', 'v' or 'w', got {loc!r}")
            normal = _FACE_OF_AXIS[_STAGGERED_AXIS[loc]]
            wall = (grid.sides == "wall",) * 4 + (True, grid.top == "wall")
            for n in range(6):
                if wall[n] and slip[_WALL_KEY_OF_FACE[n]] == FREE_SLIP and n not in normal:
                    kinds[n] = NEUMANN
        return cls(tuple(kinds), (0.0,) * 6)

    @classmethod
    def plates(cls, grid, plates, field: str) -> Boundary | None:
        """The conditions of scalar ``field`` ('T' or 'qv') under ``plates`` (the scene's ``scene.plates``:
        ``bottom`` and ``top``, each with optional ``T`` and ``qv``): :meth:`scalar` with the plates'
        values, or None when neither plate holds ``field`` (then the default applies)."""
        if plates is None:
            return None

        def get(obj, key):
            return obj.get(key) if hasattr(obj, "get") else getattr(obj, key, None)

        lo, hi = (get(plates, face) for face in ("bottom", "top"))
        lo, hi = (None if p is None else get(p, field) for p in (lo, hi))
        if lo is None and hi is None:
            return None
        return cls.scalar(grid, bottom=None if lo is None else float(lo), top=None if hi is None else float(hi))

    @classmethod
    def default(cls, grid, loc: str) -> Boundary:
        """What ``diffuse(..., bc=None, loc=loc)`` uses: :meth:`scalar` for 'c', :meth:`velocity` for u, v, w."""
        if loc not in LOCS:
            raise ValueError(f"diffusion: loc={loc!r} is not an array location; allowed: {', '.join(LOCS)}")
        return cls.scalar(grid) if loc == "c" else cls.velocity(grid)


def wall_conditions(walls) -> dict:
    """``walls`` (None, a mapping or an object with ``sides``, ``bottom``, ``top``) as a dict of the three,
    each ``no_slip`` or ``free_slip`` (missing ones no_slip); ValueError naming a bad key or value."""
    out = dict.fromkeys(WALL_KEYS, NO_SLIP)
    if walls is None:
        return out
    get = walls.get if hasattr(walls, "get") else (lambda key, default=None: getattr(walls, key, default))
    keys = set(walls.keys()) if hasattr(walls, "keys") else set(WALL_KEYS)
    unknown = sorted(keys - set(WALL_KEYS))
    if unknown:
        raise ValueError(f"scene.walls has no key(s) {', '.join(unknown)}; allowed: {', '.join(WALL_KEYS)}")
    for key in WALL_KEYS:
        c = get(key, NO_SLIP)
        c = NO_SLIP if c is None else str(c)
        if c not in WALL_CONDITIONS:
            raise ValueError(f"scene.walls.{key}={c!r} is not a wall condition; allowed: {', '.join(WALL_CONDITIONS)}")
        out[key] = c
    return out


class Rules:
    """A Boundary compiled for one array shape and location: the arrays :func:`stencil` takes.

    Per array axis a (0 = z, 1 = y, 2 = x) the active nodes are ``start[a] <= n < stop[a]``
    (a fixed boundary node or a periodic copy is not active).  At the end e (0 low, 1 high)
    of the active range the neighbour is ``q[other]`` if ``other[a, e] >= 0`` (periodic),
    else the ghost ``gc[a, e] + gs[a, e] * q_self``.  On the staggered axis ``node_mode``
    / ``node_value`` say what the first and last node are after a step: 0 computed, 1 held
    at the value, 2 (last node only) a copy of the first.
    """

    def __init__(self, bc: Boundary, loc: str, shape: tuple) -> None:
        if loc not in LOCS:
            raise ValueError(f"diffusion: loc={loc!r} is not an array location; allowed: {', '.join(LOCS)}")
        self.bc, self.loc, self.shape = bc, loc, tuple(shape)
        sa = _STAGGERED_AXIS[loc]
        self.axis = sa
        self.start = np.zeros(3, np.int64)
        self.stop = np.array(shape, np.int64)
        self.other = np.full((3, 2), -1, np.int64)
        self.gs = np.ones((3, 2))
        self.gc = np.zeros((3, 2))
        self.node_mode = np.zeros(2, np.int64)
        self.node_value = np.zeros(2)
        weights = []
        for a in range(3):
            n = shape[a]
            f_lo, f_hi = _FACE_OF_AXIS[a]
            k_lo, k_hi = bc.kinds[f_lo], bc.kinds[f_hi]
            v_lo, v_hi = bc.values[f_lo], bc.values[f_hi]
            if a == sa:
                if n < 2:
                    raise ValueError(f"diffusion: a face array needs >= 2 nodes on its normal axis, got shape {shape}")
                if k_lo == PERIODIC_BC:
                    self.stop[a] = n - 1
                    self.other[a] = (n - 2, 0)
                    self.node_mode[1] = 2
                else:
                    for e, (k, v) in enumerate(((k_lo, v_lo), (k_hi, v_hi))):
                        if k == DIRICHLET:  # the boundary node is held at v; its neighbour sees v
                            self.node_mode[e] = 1
                            self.node_value[e] = v
                            self.gs[a, e], self.gc[a, e] = 0.0, v
                            if e == 0:
                                self.start[a] = 1
                            else:
                                self.stop[a] = n - 1
                        # neumann: the node is free, ghost = itself (gs 1, gc 0)
                if self.stop[a] <= self.start[a]:
                    raise ValueError(f"diffusion: no free node on axis {a} of a {loc} array of shape {shape}")
            else:
                if k_lo == PERIODIC_BC:
                    self.other[a] = (n - 1, 0)
                else:
                    for e, (k, v) in enumerate(((k_lo, v_lo), (k_hi, v_hi))):
                        if k == DIRICHLET:  # ghost = 2 v - interior: v on the face, half a cell out
                            self.gs[a, e], self.gc[a, e] = -1.0, 2.0 * v
            weights.append(self._max_weight(a))
        # forward-Euler stencil weight: the largest diagonal of -h^2 L / D (6 for zero-flux or periodic)
        self.weight = float(sum(weights))

    def _max_weight(self, a: int) -> float:
        lo, hi = int(self.start[a]), int(self.stop[a])

        def end(e: int, node: int) -> float:
            o = int(self.other[a, e])
            if o >= 0:
                return 0.0 if o == node else 1.0
            return 1.0 - float(self.gs[a, e])

        if hi - lo == 1:
            return end(0, lo) + end(1, lo)
        w = max(end(0, lo) + 1.0, 1.0 + end(1, hi - 1))
        return max(w, 2.0) if hi - lo >= 3 else w

    @property
    def affine(self) -> bool:
        """True when the boundary adds a constant (a nonzero Dirichlet value)."""
        return bool(np.any(self.gc != 0.0)) or bool(np.any(self.node_value != 0.0))


@jit(parallel=True)
def stencil(x, c, d, var, s_lin, s_con, start, stop, other, gs, gc, out, diag, with_diag):
    """On the active nodes: ``out = x + s_lin * L x + s_con * C``, ``diag`` = the diagonal of I + s_lin L.

    L x = sum over the six neighbours of D_f (x_nb - x): D_f the mean of the two nodes'
    coefficients (``c`` if ``var``, else the float ``d``), at a boundary end the node's own;
    the neighbour is ``x[other]`` across a periodic end, else the ghost ``gs x`` whose
    constant ``gc`` goes into C = sum D_f gc.  Forward Euler: s_lin = s_con = dt / h^2;
    the implicit matrix I - theta s L: s_lin = -theta s, s_con = 0.  Inactive nodes are
    not written; ``diag`` only ``if with_diag``.  Accumulation in the order x-, x+, y-, y+, z-, z+.
    """
    k0, j0, i0 = start[0], start[1], start[2]
    k1, j1, i1 = stop[0], stop[1], stop[2]
    for k in prange(k0, k1):
        for j in range(j0, j1):
            for i in range(i0, i1):
                xc = x[k, j, i]
                cc = c[k, j, i] if var else d
                lin = 0.0
                con = 0.0
                dg = 0.0
                # x-
                if i > i0:
                    df = 0.5 * (cc + c[k, j, i - 1]) if var else d
                    lin += df * (x[k, j, i - 1] - xc)
                    dg += df
                elif other[2, 0] >= 0:
                    o = other[2, 0]
                    if o != i:
                        df = 0.5 * (cc + c[k, j, o]) if var else d
                        lin += df * (x[k, j, o] - xc)
                        dg += df
                else:
                    lin += cc * (gs[2, 0] - 1.0) * xc
                    con += cc * gc[2, 0]
                    dg += cc * (1.0 - gs[2, 0])
                # x+
                if i < i1 - 1:
                    df = 0.5 * (cc + c[k, j, i + 1]) if var else d
                    lin += df * (x[k, j, i + 1] - xc)
                    dg += df
                elif other[2, 1] >= 0:
                    o = other[2, 1]
                    if o != i:
                        df = 0.5 * (cc + c[k, j, o]) if var else d
                        lin += df * (x[k, j, o] - xc)
                        dg += df
                else:
                    lin += cc * (gs[2, 1] - 1.0) * xc
                    con += cc * gc[2, 1]
                    dg += cc * (1.0 - gs[2, 1])
                # y-
                if j > j0:
                    df = 0.5 * (cc + c[k, j - 1, i]) if var else d
                    lin += df * (x[k, j - 1, i] - xc)
                    dg += df
                elif other[1, 0] >= 0:
                    o = other[1, 0]
                    if o != j:
                        df = 0.5 * (cc + c[k, o, i]) if var else d
                        lin += df * (x[k, o, i] - xc)
                        dg += df
                else:
                    lin += cc * (gs[1, 0] - 1.0) * xc
                    con += cc * gc[1, 0]
                    dg += cc * (1.0 - gs[1, 0])
                # y+
                if j < j1 - 1:
                    df = 0.5 * (cc + c[k, j + 1, i]) if var else d
                    lin += df * (x[k, j + 1, i] - xc)
                    dg += df
                elif other[1, 1] >= 0:
                    o = other[1, 1]
                    if o != j:
                        df = 0.5 * (cc + c[k, o, i]) if var else d
                        lin += df * (x[k, o, i] - xc)
                        dg += df
                else:
                    lin += cc * (gs[1, 1] - 1.0) * xc
                    con += cc * gc[1, 1]
                    dg += cc * (1.0 - gs[1, 1])
                # z-
                if k > k0:
                    df = 0.5 * (cc + c[k - 1, j, i]) if var else d
                    lin += df * (x[k - 1, j, i] - xc)
                    dg += df
                elif other[0, 0] >= 0:
                    o = other[0, 0]
                    if o != k:
                        df = 0.5 * (cc + c[o, j, i]) if var else d
                        lin += df * (x[o, j, i] - xc)
                        dg += df
                else:
                    lin += cc * (gs[0, 0] - 1.0) * xc
                    con += cc * gc[0, 0]
                    dg += cc * (1.0 - gs[0, 0])
                # z+
                if k < k1 - 1:
                    df = 0.5 * (cc + c[k + 1, j, i]) if var else d
                    lin += df * (x[k + 1, j, i] - xc)
                    dg += df
                elif other[0, 1] >= 0:
                    o = other[0, 1]
                    if o != k:
                        df = 0.5 * (cc + c[o, j, i]) if var else d
                        lin += df * (x[o, j, i] - xc)
                        dg += df
                else:
                    lin += cc * (gs[0, 1] - 1.0) * xc
                    con += cc * gc[0, 1]
                    dg += cc * (1.0 - gs[0, 1])
                if s_con != 0.0:
                    out[k, j, i] = xc + (s_lin * lin + s_con * con)
                else:
                    out[k, j, i] = xc + s_lin * lin
                if with_diag:
                    diag[k, j, i] = 1.0 - s_lin * dg


@jit(parallel=True)
def boundary_nodes(out, axis, node_mode, node_value):
    """Set the staggered axis's first / last node of ``out``: mode 1 the value, mode 2 (last) a copy of the first."""
    nz, ny, nx = out.shape
    if axis == 0:
        for j in prange(ny):
            for i in range(nx):
                if node_mode[0] == 1:
                    out[0, j, i] = node_value[0]
                if node_mode[1] == 1:
                    out[nz - 1, j, i] = node_value[1]
                elif node_mode[1] == 2:
                    out[nz - 1, j, i] = out[0, j, i]
    elif axis == 1:
        for k in prange(nz):
            for i in range(nx):
                if node_mode[0] == 1:
                    out[k, 0, i] = node_value[0]
                if node_mode[1] == 1:
                    out[k, ny - 1, i] = node_value[1]
                elif node_mode[1] == 2:
                    out[k, ny - 1, i] = out[k, 0, i]
    elif axis == 2:
        for k in prange(nz):
            for j in range(ny):
                if node_mode[0] == 1:
                    out[k, j, 0] = node_value[0]
                if node_mode[1] == 1:
                    out[k, j, nx - 1] = node_value[1]
                elif node_mode[1] == 2:
                    out[k, j, nx - 1] = out[k, j, 0]


def apply_stencil(rules: Rules, x, coeff, s_lin, s_con, out, diag=None) -> None:
    """:func:`stencil` with ``coeff`` a float or an array of x's shape; ``diag`` written if given."""
    with_diag = diag is not None
    dg = diag if with_diag else out
    if np.ndim(coeff) == 0:
        stencil(
            x,
            x,
            float(coeff),
            False,
            s_lin,
            s_con,
            rules.start,
            rules.stop,
            rules.other,
            rules.gs,
            rules.gc,
            out,
            dg,
            with_diag,
        )
    else:
        stencil(
            x,
            coeff,
            0.0,
            True,
            s_lin,
            s_con,
            rules.start,
            rules.stop,
            rules.other,
            rules.gs,
            rules.gc,
            out,
            dg,
            with_diag,
        )


class RulesCache:
    """Compiled rules per (Boundary, loc, shape), and the default Boundary per (grid, loc): built once."""

    def __init__(self) -> None:
        self._rules: dict = {}
        self._default: dict = {}

    def get(self, grid, bc, loc: str, shape) -> Rules:
        if bc is None:
            key = (grid, loc)
            bc = self._default.get(key)
            if bc is None:
                bc = self._default[key] = Boundary.default(grid, loc)
        key = (bc, loc, tuple(shape))
        r = self._rules.get(key)
        if r is None:
            expected = {"c": grid.shape, "u": grid.shape_u, "v": grid.shape_v, "w": grid.shape_w}.get(loc)
            if expected is None:
                raise ValueError(f"diffusion: loc={loc!r} is not an array location; allowed: {', '.join(LOCS)}")
            if tuple(shape) != expected:
                raise ValueError(f"diffusion: a {loc!r} array must have shape {expected}, got {tuple(shape)}")
            r = self._rules[key] = Rules(bc, loc, shape)
        return r
