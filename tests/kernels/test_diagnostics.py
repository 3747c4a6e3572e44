"""Diagnostics against cases with known answers."""

from __future__ import annotations

import numpy as np

from steamlab.core.grid import MacGrid
from steamlab.kernels import reductions as dg


def test_steam_radius_uniform_centre_and_walls():
    n = 200
    uniform = np.ones((2, n, n))
    assert abs(dg.steam_radius(uniform) - dg.UNIFORM_STEAM_RADIUS) < 1e-4
    assert abs(dg.UNIFORM_STEAM_RADIUS - 0.3826) < 1e-4
    centre = np.zeros((2, n, n))
    centre[:, n // 2 - 2 : n // 2 + 2, n // 2 - 2 : n // 2 + 2] = 1.0
    assert dg.steam_radius(centre) < 0.02
    walls = np.zeros((2, n, n))
    walls[:, :, :3] = walls[:, :, -3:] = 1.0
    assert dg.steam_radius(walls) > 0.5
    assert dg.steam_radius(np.zeros((2, 4, 4))) == 0.0


def test_plume_asymmetry_of_an_offset_blob():
    q = np.zeros((4, 20, 40))
    q[:, 10, 30] = 1.0  # centre of cell 30 is x = 30.5 of 40: offset 10.5 / 40
    assert abs(dg.plume_asymmetry(q, 1.0) - np.hypot(10.5 / 40, 0.5 / 20)) < 1e-12
    q[:] = 1.0
    assert dg.plume_asymmetry(q, 1.0) < 1e-12


def test_circulation_index_roll_versus_plume():
    g = MacGrid(16, 16, 8)
    u, v = g.zeros("u"), g.zeros("v")
    u[:4] = 1.0  # inflow below, return flow above: one domain-filling roll
    u[4:] = -1.0
    u[:, :, 0] = u[:, :, -1] = 0.0
    assert dg.circulation_index(u, v) > 0.85
    u[:] = 0.0
    u[:, :, 1:8] = 1.0  # a symmetric plume: converging left and right halves
    u[:, :, 9:16] = -1.0
    assert dg.circulation_index(u, v) < 1e-12


def test_nusselt_is_one_for_pure_conduction():
    g = MacGrid(6, 5, 20)
    z = g.centres("z")
    T_s, T_a, H = 2.0, 1.0, g.nz * g.h
    # linear conduction profile from the surface layer to the ambient value at the top
    T = np.broadcast_to((T_s + (T_a - T_s) * (z - z[0]) / (H - z[0]))[:, None, None], g.shape).copy()
    T[0] = T_s
    nu = dg.nusselt(T, g.zeros("w"), 0.05, T_a, g.h)
    assert abs(nu - H / (H - z[0])) < 1e-12  # the conductive flux over depth H - h/2 against H


def test_kinetic_energy_and_speeds():
    g = MacGrid(4, 3, 5)
    u, v, w = g.zeros("u"), g.zeros("v"), g.zeros("w")
    u[:] = 2.0
    assert dg.kinetic_energy(u, v, w, 1.0) == 0.5 * 4.0 * u.size
    assert dg.max_face_speed(u, v, w) == 2.0
    assert dg.max_centre_speed(u, v, w) == 2.0
    w[2, 1, 1] = np.nan
    assert np.isnan(dg.max_centre_speed(u, v, w))
