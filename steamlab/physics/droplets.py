"""Steam droplets on the grid: deposit (stage 1), phase change (stage 2), motion (stage 6).

docs/model.md#step-order.  Units are the thesis's grid units: lengths in h, densities (T is a
temperature, qv and steam are water mass per volume), droplet masses in density x
volume, so a cell holds ``steam * h**3`` of condensed water.

Phase change (eqs. 2.8-2.9 with decisions 5 and 6): per cell
q_s = min(S_a exp(-S_b / (T + S_s)), qv + qc), C = min(1, alpha dt) (qv - q_s), and
C = max(C, -qc) when qv < q_s.  Condensation spawns droplets of ``particle_mass``
each, floor(n) of them plus one more with probability frac(n), n = C h^3 /
particle_mass; evaporation takes |C| h^3 off the cell's droplets in index order.
Vapour, temperature and steam are updated with the mass actually moved, so
vapour + droplet mass is conserved to round-off and T changes by exactly Q times the
condensed density.  When the droplet arrays are full, condensate that finds no slot
stays vapour and is reported as ``capped_mass`` (slots go to cells in increasing cell
index, i.e. bottom layer first); no mass is ever dropped.

All per-cell and per-droplet work is in numba kernels; every parallel loop writes
disjoint cells or droplets, and every sum is serial, so results depend only on the
seed and the step number, not on the thread count.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import prange

from steamlab.core.grid import MacGrid
from steamlab.core.state import Droplets
from steamlab.kernels.interp import periodic_mask, sample_velocity
from steamlab.kernels.jit import jit
from steamlab.physics.rng import uniform
from steamlab.physics.saturation import law_code, saturation_density

# A droplet left with less than this fraction of particle_mass after evaporation is
# taken whole, so round-off never leaves near-massless droplets behind; the extra mass
# is accounted like the rest, so conservation stays exact.
_GHOST_FRACTION = 1e-9


@dataclass
class PhaseStats:
    """One phase-change stage: masses (density x volume) moved and droplets created/deleted."""

    condensed_mass: float = 0.0
    evaporated_mass: float = 0.0
    spawned: int = 0
    removed: int = 0
    capped_mass: float = 0.0


@dataclass
class MotionStats:
    """One motion stage: mass and count of droplets that left through an open top or side
    (``top_*``) or fell into the water (``water_*``)."""

    top_mass: float = 0.0
    top_count: int = 0
    water_mass: float = 0.0
    water_count: int = 0


# ---------------------------------------------------------------- kernels


@jit
def _axis_index(x, inv_h, n):
    i = int(math.floor(x * inv_h))
    if i < 0:
        return 0
    if i > n - 1:
        return n - 1
    return i


@jit(parallel=True)
def _zero_counts(cell_count):
    for c in prange(cell_count.shape[0]):
        cell_count[c] = 0


@jit(parallel=True)
def _slab_sums(counts, nz, per_slab, slab_total):
    """slab_total[k] = sum of the integer counts of slab k's cells (per_slab cells each)."""
    for k in prange(nz):
        t = 0
        for c in range(k * per_slab, (k + 1) * per_slab):
            t += counts[c]
        slab_total[k] = t


@jit
def _slab_prefix(slab_total, nz, slab_start):
    """Exclusive prefix sum over the slabs; returns the total."""
    s = 0
    for k in range(nz):
        slab_start[k] = s
        s += slab_total[k]
    return s


@jit(parallel=True)
def _cell_starts(cell_count, nz, per_slab, slab_start, cell_start):
    """cell_start = exclusive prefix sum of cell_count (each slab from its own start); counts reset."""
    for k in prange(nz):
        s = slab_start[k]
        for c in range(k * per_slab, (k + 1) * per_slab):
            cell_start[c] = s
            s += cell_count[c]
            cell_count[c] = 0


@jit
def _sort_by_cell(x, y, z, n, inv_h, nx, ny, nz, cell_of, cell_count, cell_start, order, slab_total, slab_start):
    """Stable counting sort of the first n droplets by cell: O(n) serial passes over the droplets,
    the O(ncells) passes parallel over z-slabs (integer sums: the same for any thread count)."""
    ncells = nx * ny * nz
    _zero_counts(cell_count)
    for p in range(n):
        i = _axis_index(x[p], inv_h, nx)
        j = _axis_index(y[p], inv_h, ny)
        k = _axis_index(z[p], inv_h, nz)
        c = (k * ny + j) * nx + i
        cell_of[p] = c
        cell_count[c] += 1
    _slab_sums(cell_count, nz, nx * ny, slab_total)
    total = _slab_prefix(slab_total, nz, slab_start)
    _cell_starts(cell_count, nz, nx * ny, slab_start, cell_start)
    cell_start[ncells] = total
    for p in range(n):
        c = cell_of[p]
        order[cell_start[c] + cell_count[c]] = p
        cell_count[c] += 1


@jit(parallel=True)
def _deposit_steam(m, order, cell_start, vol, steam):
    """steam[cell] = sum of the cell's droplet masses (in index order) / h^3."""
    nz, ny, nx = steam.shape
    for k in prange(nz):
        for j in range(ny):
            c0 = (k * ny + j) * nx
            for i in range(nx):
                c = c0 + i
                s = 0.0
                for q in range(cell_start[c], cell_start[c + 1]):
                    s += m[order[q]]
                steam[k, j, i] = s / vol


@jit(parallel=True)
def _phase_evaporate_and_count(
    T,
    qv,
    steam,
    m,
    order,
    cell_start,
    rate,
    S_a,
    S_b,
    S_s,
    law,
    Q,
    pm,
    vol,
    seed,
    step,
    spawn_count,
    evap_mass,
    died,
    k0,
    slab_evap,
    slab_died,
    slab_spawn,
    solid,
    has_solid,
):
    """Per cell: the amount C (2.8-2.9, decision 5); evaporate now, or count the spawns (decision 6).

    Layers k < k0 (the water surface's held values) and solid cells (``solid``, if ``has_solid``)
    take no part.  Per z-slab k: the mass
    evaporated, the droplets emptied and the spawns asked for (``slab_*``, in cell order).
    """
    nz, ny, nx = T.shape
    ghost = _GHOST_FRACTION * pm
    for k in prange(nz):
        se = 0.0
        sd = 0
        ss = 0
        for j in range(ny):
            for i in range(nx):
                c = (k * ny + j) * nx + i
                _phase_cell(
                    T,
                    qv,
                    steam,
                    m,
                    order,
                    cell_start,
                    rate,
                    S_a,
                    S_b,
                    S_s,
                    law,
                    Q,
                    pm,
                    vol,
                    seed,
                    step,
                    spawn_count,
                    evap_mass,
                    died,
                    k0,
                    ghost,
                    k,
                    j,
                    i,
                    c,
                    has_solid and solid[k, j, i] != 0,
                )
                se += evap_mass[c]
                sd += died[c]
                ss += spawn_count[c]
        slab_evap[k] = se
        slab_died[k] = sd
        slab_spawn[k] = ss


@jit(inline="always")  # inlined into the prange body (noalias)
def _phase_cell(
    T,
    qv,
    steam,
    m,
    order,
    cell_start,
    rate,
    S_a,
    S_b,
    S_s,
    law,
    Q,
    pm,
    vol,
    seed,
    step,
    spawn_count,
    evap_mass,
    died,
    k0,
    ghost,
    k,
    j,
    i,
    c,
    in_solid,
):
    """Cell (k, j, i) (flat index c) of :func:`_phase_evaporate_and_count`."""
    spawn_count[c] = 0
    evap_mass[c] = 0.0
    died[c] = 0
    if k < k0 or in_solid:
        return
    qvc = qv[k, j, i]
    qcc = steam[k, j, i]
    if qvc == 0.0 and qcc == 0.0:  # dry and no droplets: q_s = 0, nothing moves (and no exp)
        return
    qs = min(saturation_density(T[k, j, i], S_a, S_b, S_s, law), qvc + qcc)
    excess = qvc - qs
    amount = rate * excess
    if excess < 0.0:
        amount = max(amount, -qcc)
    if amount > 0.0:
        nf = amount * vol / pm
        cnt = int(math.floor(nf))
        if uniform(seed, step, c, 0) < nf - cnt:
            cnt += 1
        # never condense more vapour than the cell holds
        cap = int(math.floor(qvc * vol / pm))
        if cnt > cap:
            cnt = cap
        while cnt > 0 and cnt * pm / vol > qvc:
            cnt -= 1
        spawn_count[c] = cnt
    elif amount < 0.0:
        remaining = -amount * vol
        removed = 0.0
        nd = 0
        for q in range(cell_start[c], cell_start[c + 1]):
            if remaining <= 0.0:
                break
            p = order[q]
            mp = m[p]
            take = min(mp, remaining)
            left = mp - take
            if left <= ghost:
                take = mp
                left = 0.0
            m[p] = left
            removed += take
            remaining -= take
            if left == 0.0:
                nd += 1
        if removed > 0.0:
            r = removed / vol
            qv[k, j, i] = qvc + r
            T[k, j, i] -= Q * r
            steam[k, j, i] = qcc - r
        evap_mass[c] = removed
        died[c] = nd


@jit(inline="always")
def _move_droplet(x, y, z, vx, vy, vz, m, src, dst):
    """Copy droplet ``src`` into slot ``dst`` (stable compaction)."""
    x[dst] = x[src]
    y[dst] = y[src]
    z[dst] = z[src]
    vx[dst] = vx[src]
    vy[dst] = vy[src]
    vz[dst] = vz[src]
    m[dst] = m[src]


@jit(parallel=True)
def _allocate_slabs(spawn_count, nz, per_slab, slab_start, free, spawn_start, granted):
    """Each cell's slot range: cells in increasing index, each slab from its own start (the
    slots granted before it, capped at ``free``), a cell getting at most what is left."""
    for k in prange(nz):
        s = slab_start[k]
        for c in range(k * per_slab, (k + 1) * per_slab):
            g = min(spawn_count[c], free - s)
            if g < 0:
                g = 0
            spawn_start[c] = s
            granted[c] = g
            s += g


@jit
def _phase_compact_and_allocate(
    x,
    y,
    z,
    vx,
    vy,
    vz,
    m,
    n,
    capacity,
    spawn_count,
    spawn_start,
    granted,
    slab_evap,
    slab_died,
    slab_spawn,
    slab_start,
    nz,
):
    """Sum the evaporation (over the slab sums, in slab order), delete massless droplets (serial,
    stable), give each cell its slots.

    Slots are handed out in increasing cell index; a cell that finds the arrays full
    gets fewer than it asked for.  Returns (n_alive, n_spawn, n_capped, evaporated, n_died).
    """
    ncells = spawn_count.shape[0]
    evaporated = 0.0
    n_died = 0
    for k in range(nz):
        evaporated += slab_evap[k]
        n_died += slab_died[k]
    w = n
    if n_died > 0:
        w = 0
        for p in range(n):
            if m[p] > 0.0:
                if w != p:
                    _move_droplet(x, y, z, vx, vy, vz, m, p, w)
                w += 1
        n_died = n - w
    free = capacity - w
    asked = 0
    for k in range(nz):  # the slots granted before slab k: min(spawns asked before it, free)
        slab_start[k] = min(asked, free)
        asked += slab_spawn[k]
    given = min(asked, free)
    _allocate_slabs(spawn_count, nz, ncells // nz, slab_start, free, spawn_start, granted)
    spawn_start[ncells] = given
    return w, given, asked - given, evaporated, n_died


@jit(parallel=True)
def _phase_spawn(
    T, qv, steam, u, v, w, x, y, z, vx, vy, vz, m, n0, spawn_start, granted, Q, pm, h, vol, seed, step, per
):
    """Write each cell's new droplets into its slot range; update qv, T and steam with their mass."""
    nz, ny, nx = T.shape
    inv_h = 1.0 / h
    for c in prange(nx * ny * nz):
        g = granted[c]
        if g == 0:
            continue
        i = c % nx
        j = (c // nx) % ny
        k = c // (nx * ny)
        base = n0 + spawn_start[c]
        for s in range(g):
            p = base + s
            px = (i + uniform(seed, step, c, 3 * s + 1)) * h
            py = (j + uniform(seed, step, c, 3 * s + 2)) * h
            pz = (k + uniform(seed, step, c, 3 * s + 3)) * h
            ax, ay, az = sample_velocity(u, v, w, px, py, pz, inv_h, per)
            x[p] = px
            y[p] = py
            z[p] = pz
            vx[p] = ax
            vy[p] = ay
            vz[p] = az
            m[p] = pm
        r = g * pm / vol
        qv[k, j, i] -= r
        T[k, j, i] += Q * r
        steam[k, j, i] += r


@jit
def _side(px, vx, L, code):
    """One horizontal coordinate after a move: (position, velocity, left).

    Wall: reflected inside [0, L], normal velocity 0.  Periodic: wrapped into [0, L).
    Open: ``left`` when outside.
    """
    if code == 1:
        if px < 0.0 or px >= L:
            px = px - L * math.floor(px / L)
            if px >= L:
                px = 0.0
        return px, vx, False
    if px < 0.0 or px > L:
        if code == 2:
            return px, vx, True
        px = -px if px < 0.0 else 2.0 * L - px
        vx = 0.0
        px = min(max(px, 0.0), L)  # a step longer than the box overshoots the reflection
    return px, vx, False


@jit(parallel=True)
def _advance(x, y, z, vx, vy, vz, n, dt, Lx, Ly, Lz, bs, bt, fate, floor_wall=False):
    """Position += velocity dt, then the boundaries (``bs`` side code, ``bt`` top code):
    walls reflect (normal velocity -> 0), periodic sides wrap; fate 1 marks droplets that
    left through an open top or side, 2 those that fell into the water, 0 the rest.  With
    ``floor_wall`` (no water surface) the floor is a wall like the others: nothing falls out."""
    for p in prange(n):
        px, vxp, out_x = _side(x[p] + vx[p] * dt, vx[p], Lx, bs)
        py, vyp, out_y = _side(y[p] + vy[p] * dt, vy[p], Ly, bs)
        pz = z[p] + vz[p] * dt
        vzp = vz[p]
        if pz > Lz and bt == 0:
            pz = max(2.0 * Lz - pz, 0.0)
            vzp = 0.0
        elif pz < 0.0 and floor_wall:
            pz = min(-pz, Lz)
            vzp = 0.0
        x[p] = px
        y[p] = py
        z[p] = pz
        vx[p] = vxp
        vy[p] = vyp
        vz[p] = vzp
        if out_x or out_y or (pz >= Lz and bt == 2):
            fate[p] = 1
        elif pz < 0.0:
            fate[p] = 2
        else:
            fate[p] = 0


@jit(inline="always")
def _in_solid(solid, px, py, pz, inv_h):
    nz, ny, nx = solid.shape
    i = min(max(int(math.floor(px * inv_h)), 0), nx - 1)
    j = min(max(int(math.floor(py * inv_h)), 0), ny - 1)
    k = min(max(int(math.floor(pz * inv_h)), 0), nz - 1)
    return solid[k, j, i] != 0


@jit(parallel=True)
def _advance_solid(x, y, z, vx, vy, vz, n, dt, Lx, Ly, Lz, bs, bt, fate, solid, h, floor_wall=False):
    """:func:`_advance` around solid cells: the move is split into sub-moves of less than one cell
    per axis (so no wall is tunnelled through), each made axis by axis; an axis whose move would
    end in a solid cell is not moved and its velocity is zeroed (an inelastic stop at the wall).
    A droplet that starts outside the solids therefore never ends inside one.  ``floor_wall`` as
    in :func:`_advance`."""
    inv_h = 1.0 / h
    for p in prange(n):
        px, py, pz = x[p], y[p], z[p]
        vxp, vyp, vzp = vx[p], vy[p], vz[p]
        dist = max(abs(vxp), abs(vyp), abs(vzp)) * dt * inv_h
        # strictly shorter than a cell: a sub-move of exactly one cell from an ulp before a face
        # can round into the cell after next, i.e. across a one-cell wall ((4 - ulp) + 1 = 5.0)
        nsub = max(1, int(math.ceil(dist * (1.0 + 1e-9))))
        sdt = dt / nsub
        f = 0
        for _s in range(nsub):
            qx, qvx, out_x = _side(px + vxp * sdt, vxp, Lx, bs)
            if out_x:
                f = 1
                break
            if _in_solid(solid, qx, py, pz, inv_h):
                vxp = 0.0
            else:
                px, vxp = qx, qvx
            qy, qvy, out_y = _side(py + vyp * sdt, vyp, Ly, bs)
            if out_y:
                f = 1
                break
            if _in_solid(solid, px, qy, pz, inv_h):
                vyp = 0.0
            else:
                py, vyp = qy, qvy
            qz = pz + vzp * sdt
            qvz = vzp
            if qz > Lz and bt == 0:
                qz = max(2.0 * Lz - qz, 0.0)
                qvz = 0.0
            if qz >= Lz and bt == 2:
                f = 1
                break
            if qz < 0.0 and floor_wall:
                qz = min(-qz, Lz)
                qvz = 0.0
            elif qz < 0.0:
                f = 2
                break
            if _in_solid(solid, px, py, qz, inv_h):
                vzp = 0.0
            else:
                pz, vzp = qz, qvz
        x[p] = px
        y[p] = py
        z[p] = pz
        vx[p] = vxp
        vy[p] = vyp
        vz[p] = vzp
        fate[p] = f


@jit
def _compact_leavers(x, y, z, vx, vy, vz, m, n, fate):
    """Serial stable compaction of the droplets with fate 0; returns
    (n_alive, top_mass, top_count, water_mass, water_count)."""
    w = 0
    top_mass = 0.0
    water_mass = 0.0
    top_count = 0
    water_count = 0
    for p in range(n):
        f = fate[p]
        if f == 0:
            if w != p:
                _move_droplet(x, y, z, vx, vy, vz, m, p, w)
            w += 1
        elif f == 1:
            top_mass += m[p]
            top_count += 1
        else:
            water_mass += m[p]
            water_count += 1
    return w, top_mass, top_count, water_mass, water_count


# ---------------------------------------------------------------- the stage object


def _check(cond: bool, key: str, msg: str) -> None:
    if not cond:
        raise ValueError(f"{key}: {msg}")


class DropletPhysics:
    """Deposit, phase change and motion of the steam droplets of one run (docs/model.md#step-order, stages 1, 2, 6).

    ``alpha`` is the condensation rate (1/time, decision 5), ``S_a, S_b, S_s`` the
    saturation constants of (2.9) and ``saturation`` its law (``thesis`` or ``buck``,
    steamlab.physics.saturation), ``Q`` the latent heat (temperature rise per unit
    condensed density), ``particle_mass`` the mass of a new droplet, ``seed`` the
    random seed of the spawn positions, ``surface_layers`` the number of bottom cell layers
    that hold the water surface's fixed values and so take no part in the phase change
    (the stepper passes 1, or 0 without a water surface), ``floor`` what droplets find at z = 0:
    ``water`` (they fall in and leave, ``water_mass``) or ``wall`` (they reflect, as at the other
    walls; the stepper's choice with ``scene.terms.emitter=false``).  All work arrays are allocated here.
    """

    def __init__(
        self,
        grid: MacGrid,
        droplets: Droplets,
        alpha: float,
        S_a: float,
        S_b: float,
        S_s: float,
        Q: float,
        particle_mass: float,
        seed: int,
        surface_layers: int = 0,
        saturation: str = "thesis",
        solids=None,
        floor: str = "water",
    ):
        fin = math.isfinite
        _check(floor in ("water", "wall"), "floor", f"the floor is water or wall, got {floor!r}")
        _check(fin(alpha) and alpha >= 0, "scene.alpha", f"condensation rate must be finite and >= 0, got {alpha!r}")
        _check(fin(S_a) and S_a >= 0, "scene.S_a", f"saturation scale must be finite and >= 0, got {S_a!r}")
        _check(fin(S_b) and S_b >= 0, "scene.S_b", f"saturation exponent must be finite and >= 0, got {S_b!r}")
        _check(fin(S_s), "scene.S_s", f"saturation temperature offset must be finite, got {S_s!r}")
        _check(fin(Q) and Q >= 0, "scene.Q", f"latent heat must be finite and >= 0, got {Q!r}")
        _check(
            fin(particle_mass) and particle_mass > 0,
            "scene.particle_mass",
            f"droplet mass must be finite and > 0, got {particle_mass!r}",
        )
        _check(
            isinstance(seed, (int, np.integer)) and 0 <= int(seed) < 2**63,
            "seed",
            f"must be an integer in [0, 2**63), got {seed!r}",
        )
        self.grid = grid
        self.droplets = droplets
        self.alpha = float(alpha)
        self.S_a = float(S_a)
        self.S_b = float(S_b)
        self.S_s = float(S_s)
        self.law = law_code(saturation)
        self.Q = float(Q)
        self.particle_mass = float(particle_mass)
        self.seed = int(seed)
        self.surface_layers = int(surface_layers)
        self.floor_wall = floor == "wall"  # no water surface: droplets reaching z = 0 reflect, none removed
        # solid obstacles (steamlab.physics.solids): no phase change in them, droplets stopped at them
        self.has_solid = solids is not None
        self.solid = solids.cell if solids is not None else np.zeros((1, 1, 1), np.uint8)
        ncells = grid.ncells
        cap = droplets.capacity
        # counting sort of the droplets by cell (valid from deposit() to the next phase_change()/move())
        self.cell_start = np.zeros(ncells + 1, dtype=np.int64)
        self.cell_count = np.zeros(ncells + 1, dtype=np.int64)
        self.order = np.zeros(cap, dtype=np.int64)
        self.cell_of = np.zeros(cap, dtype=np.int64)
        # per-cell phase-change work arrays
        self.spawn_count = np.zeros(ncells, dtype=np.int64)
        self.spawn_start = np.zeros(ncells + 1, dtype=np.int64)
        self.granted = np.zeros(ncells, dtype=np.int64)
        self.evap_mass = np.zeros(ncells, dtype=np.float64)
        self.died = np.zeros(ncells, dtype=np.int64)
        nz = grid.nz
        self.slab_total, self.slab_start = np.zeros(nz, np.int64), np.zeros(nz, np.int64)
        self.slab_evap, self.slab_died, self.slab_spawn = np.zeros(nz), np.zeros(nz, np.int64), np.zeros(nz, np.int64)
        # per-droplet fate in move(): 0 stays, 1 left through the top, 2 fell into the water
        self.fate = np.zeros(cap, dtype=np.uint8)
        self._sorted_n = -1

    def deposit(self, steam: np.ndarray) -> None:
        """Stage 1: steam[cell] = (sum of its droplets' masses) / h^3; rebuild the stable cell sort."""
        g, d = self.grid, self.droplets
        if steam.shape != g.shape:
            raise ValueError(f"deposit: steam has shape {steam.shape}, the grid needs {g.shape}")
        _sort_by_cell(
            d.x,
            d.y,
            d.z,
            d.n,
            1.0 / g.h,
            g.nx,
            g.ny,
            g.nz,
            self.cell_of,
            self.cell_count,
            self.cell_start,
            self.order,
            self.slab_total,
            self.slab_start,
        )
        _deposit_steam(d.m, self.order, self.cell_start, g.cell_volume, steam)
        self._sorted_n = d.n

    def phase_change(
        self,
        T: np.ndarray,
        qv: np.ndarray,
        steam: np.ndarray,
        u: np.ndarray,
        v: np.ndarray,
        w: np.ndarray,
        dt: float,
        step: int,
    ) -> PhaseStats:
        """Stage 2: condense or evaporate per cell, in place on T, qv, steam and the droplets.

        ``steam`` must be the one filled by :meth:`deposit` for the current droplets;
        ``step`` selects the random numbers (draws are a function of seed, step, cell).
        """
        d, g = self.droplets, self.grid
        if self._sorted_n != d.n:
            raise RuntimeError("DropletPhysics.phase_change needs deposit(steam) first, on the current droplets")
        if not (math.isfinite(dt) and dt >= 0):
            raise ValueError(f"run.dt must be finite and >= 0, got {dt!r}")
        for name, arr, shp in (
            ("T", T, g.shape),
            ("qv", qv, g.shape),
            ("steam", steam, g.shape),
            ("u", u, g.shape_u),
            ("v", v, g.shape_v),
            ("w", w, g.shape_w),
        ):
            if arr.shape != shp:
                raise ValueError(f"phase_change: {name} has shape {arr.shape}, the grid needs {shp}")
        self._sorted_n = -1
        rate = min(1.0, self.alpha * dt)
        vol = g.cell_volume
        pm = self.particle_mass
        _phase_evaporate_and_count(
            T,
            qv,
            steam,
            d.m,
            self.order,
            self.cell_start,
            rate,
            self.S_a,
            self.S_b,
            self.S_s,
            self.law,
            self.Q,
            pm,
            vol,
            self.seed,
            int(step),
            self.spawn_count,
            self.evap_mass,
            self.died,
            self.surface_layers,
            self.slab_evap,
            self.slab_died,
            self.slab_spawn,
            self.solid,
            self.has_solid,
        )
        n0, n_spawn, n_capped, evaporated, n_died = _phase_compact_and_allocate(
            d.x,
            d.y,
            d.z,
            d.vx,
            d.vy,
            d.vz,
            d.m,
            d.n,
            d.capacity,
            self.spawn_count,
            self.spawn_start,
            self.granted,
            self.slab_evap,
            self.slab_died,
            self.slab_spawn,
            self.slab_start,
            g.nz,
        )
        if n_spawn > 0:
            _phase_spawn(
                T,
                qv,
                steam,
                u,
                v,
                w,
                d.x,
                d.y,
                d.z,
                d.vx,
                d.vy,
                d.vz,
                d.m,
                n0,
                self.spawn_start,
                self.granted,
                self.Q,
                pm,
                g.h,
                vol,
                self.seed,
                int(step),
                periodic_mask(g.codes),
            )
        d.n = int(n0 + n_spawn)
        return PhaseStats(
            condensed_mass=n_spawn * pm,
            evaporated_mass=float(evaporated),
            spawned=int(n_spawn),
            removed=int(n_died),
            capped_mass=n_capped * pm,
        )

    def move(self, dt: float) -> MotionStats:
        """Stage 6: position += velocity dt; remove droplets leaving through an open top or side
        (``top_mass``, ``top_count``) or falling below z = 0 onto a water floor (``water_*``).

        Walls reflect the position back inside [0, L] and zero the normal velocity;
        periodic sides wrap it; solid obstacles stop it (:func:`_advance_solid`).
        """
        d, g = self.droplets, self.grid
        self._sorted_n = -1
        Lx, Ly, Lz = g.extent
        bs, _by, bt = g.codes
        if self.has_solid:
            _advance_solid(
                d.x,
                d.y,
                d.z,
                d.vx,
                d.vy,
                d.vz,
                d.n,
                float(dt),
                Lx,
                Ly,
                Lz,
                bs,
                bt,
                self.fate,
                self.solid,
                g.h,
                self.floor_wall,
            )
        else:
            _advance(d.x, d.y, d.z, d.vx, d.vy, d.vz, d.n, float(dt), Lx, Ly, Lz, bs, bt, self.fate, self.floor_wall)
        n, top_mass, top_count, water_mass, water_count = _compact_leavers(
            d.x, d.y, d.z, d.vx, d.vy, d.vz, d.m, d.n, self.fate
        )
        d.n = int(n)
        return MotionStats(
            top_mass=float(top_mass),
            top_count=int(top_count),
            water_mass=float(water_mass),
            water_count=int(water_count),
        )
