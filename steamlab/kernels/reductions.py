"""Reductions over the grid and the droplets for the diagnostics and the water budget: serial numba
loops (deterministic summation order, no allocation); the quantities are defined in
steamlab/records/diagnostics.py."""

from __future__ import annotations

import numpy as np

from steamlab.kernels.jit import jit


@jit
def field_sum(q):
    s = 0.0
    for v in q.ravel():
        s += v
    return s


@jit
def kinetic_energy(u, v, w, cell_volume):
    s = 0.0
    for a in u.ravel():
        s += a * a
    for a in v.ravel():
        s += a * a
    for a in w.ravel():
        s += a * a
    return 0.5 * s * cell_volume


@jit
def max_face_speed(u, v, w):
    m = 0.0
    for a in u.ravel():
        m = max(m, abs(a))
    for a in v.ravel():
        m = max(m, abs(a))
    for a in w.ravel():
        m = max(m, abs(a))
    return m


@jit
def max_centre_speed(u, v, w):
    nz, ny, nx = u.shape[0], u.shape[1], u.shape[2] - 1
    m2 = 0.0
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                a = 0.5 * (u[k, j, i] + u[k, j, i + 1])
                b = 0.5 * (v[k, j, i] + v[k, j + 1, i])
                c = 0.5 * (w[k, j, i] + w[k + 1, j, i])
                s = a * a + b * b + c * c
                if s != s:
                    return np.nan  # the NaN guard must see it
                if s > m2:
                    m2 = s
    return np.sqrt(m2)


@jit
def plume_asymmetry(steam, h):
    nz, ny, nx = steam.shape
    m = 0.0
    sx = 0.0
    sy = 0.0
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                q = steam[k, j, i]
                m += q
                sx += q * (i + 0.5)
                sy += q * (j + 0.5)
    if m <= 0.0:
        return 0.0
    dx = (sx / m - 0.5 * nx) / nx
    dy = (sy / m - 0.5 * ny) / ny
    return np.sqrt(dx * dx + dy * dy)


@jit
def steam_radius(steam):
    nz, ny, nx = steam.shape
    m = 0.0
    r = 0.0
    for k in range(nz):
        for j in range(ny):
            dy = (j + 0.5) / ny - 0.5
            for i in range(nx):
                q = steam[k, j, i]
                if q != 0.0:
                    dx = (i + 0.5) / nx - 0.5
                    m += q
                    r += q * np.sqrt(dx * dx + dy * dy)
    if m <= 0.0:
        return 0.0
    return r / m


UNIFORM_STEAM_RADIUS = (np.sqrt(2.0) + np.arcsinh(1.0)) / 6.0


@jit
def circulation_index(u, v):
    nz, ny, nx1 = u.shape
    nx = nx1 - 1
    total = 0.0
    mean_part = 0.0
    for k in range(nz):
        su = 0.0
        for j in range(ny):
            for i in range(nx):
                a = 0.5 * (u[k, j, i] + u[k, j, i + 1])
                su += a
                total += a * a
        sv = 0.0
        for j in range(ny):
            for i in range(nx):
                b = 0.5 * (v[k, j, i] + v[k, j + 1, i])
                sv += b
                total += b * b
        U = su / (nx * ny)
        V = sv / (nx * ny)
        mean_part += (U * U + V * V) * (nx * ny)
    if total <= 0.0:
        return 0.0
    return mean_part / total


@jit
def nusselt(T, w, D_t, T_a, h):
    nz, ny, nx = T.shape
    if nz < 2:
        return 0.0
    flux = 0.0
    ts = 0.0
    for j in range(ny):
        for i in range(nx):
            Tf = 0.5 * (T[0, j, i] + T[1, j, i])
            flux += w[1, j, i] * (Tf - T_a) - D_t * (T[1, j, i] - T[0, j, i]) / h
            ts += T[0, j, i]
    n = nx * ny
    flux /= n
    ts /= n
    H = nz * h
    ref = D_t * (ts - T_a) / H
    if ref == 0.0:
        return 0.0
    return flux / ref


@jit
def air_vapor(qv):
    """Vapour in the air, sum of qv over the layers above the surface layer (k >= 1), per h^3."""
    nz, ny, nx = qv.shape
    s = 0.0
    for k in range(1, nz):
        for j in range(ny):
            for i in range(nx):
                s += qv[k, j, i]
    return s


@jit
def vapor_outflow(u, v, w, qv, h, dt, bs, bt, q_in):
    """Net vapour carried out of the air column (k >= 1) through open boundaries in one step.

    The open top: sum w qv_top h^2 dt: air leaving takes the top layer's vapour, air
    entering brings the same value (a back-trace clipped at the top samples the top
    layer: zero gradient).  Open sides (``bs`` = 2): the outward face velocity times the
    boundary cell's qv where air leaves, times the room's ``q_in`` where it enters.
    Walls and periodic sides carry nothing out.
    """
    nz, ny, nx = qv.shape
    s = 0.0
    if bt == 2:
        for j in range(ny):
            for i in range(nx):
                s += w[nz, j, i] * qv[nz - 1, j, i]
    if bs == 2:
        for k in range(1, nz):
            for j in range(ny):
                a = u[k, j, nx]
                s += a * (qv[k, j, nx - 1] if a > 0.0 else q_in)
                a = u[k, j, 0]
                s -= a * (qv[k, j, 0] if a < 0.0 else q_in)
            for i in range(nx):
                a = v[k, ny, i]
                s += a * (qv[k, ny - 1, i] if a > 0.0 else q_in)
                a = v[k, 0, i]
                s -= a * (qv[k, 0, i] if a < 0.0 else q_in)
    return s * h * h * dt
