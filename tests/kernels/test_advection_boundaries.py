"""Advection across periodic sides, through open sides, and in closed boxes.

Independent answers: a uniform flow of exactly one cell per step moves every sample
by one cell, so after n steps around a periodic axis of n cells the field is back
where it started (exactly, for the schemes that sample at the departure point); the
flux-form scheme conserves the total in a closed box to round-off; through an open
side the room's value comes in, so a field equal to it stays constant and a flow
across the box replaces everything by it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.core.protocols import capabilities
from steamlab.core.registry import build, info, names

SEMI_LAGRANGIAN_FAMILY = ("semi_lagrangian", "maccormack", "bfecc")


def cfg(name, **kw):
    fields = {f.name for f in dataclasses.fields(info("advection", name).params)}
    return {"name": name, **{k: v for k, v in kw.items() if k in fields}}


def periodic_schemes():
    return [n for n in names("advection") if "periodic" in capabilities(info("advection", n).cls).sides]


@pytest.mark.parametrize("name", [n for n in SEMI_LAGRANGIAN_FAMILY])
@pytest.mark.parametrize("axis", ["x", "y"])
def test_one_cell_per_step_goes_round_the_periodic_axis(name, axis):
    g = MacGrid(12, 10, 6, sides="periodic")
    adv = build("advection", cfg(name, backtrace="euler"), grid=g, dt=1.0)
    rng = np.random.default_rng(4)
    q0 = rng.random(g.shape)
    u, v, w = g.zeros("u"), g.zeros("v"), g.zeros("w")
    if axis == "x":
        u[...] = 1.0
    else:
        v[...] = 1.0
    q, out = q0.copy(), np.empty_like(q0)
    adv.advect_scalar(g, q, u, v, w, 1.0, out)
    np.testing.assert_allclose(out, np.roll(q0, 1, axis=2 if axis == "x" else 1), atol=1e-12)
    n = g.nx if axis == "x" else g.ny
    for _ in range(n):
        adv.advect_scalar(g, q, u, v, w, 1.0, out)
        q, out = out, q
    np.testing.assert_allclose(q, q0, atol=1e-10)


@pytest.mark.parametrize("name", SEMI_LAGRANGIAN_FAMILY + ("muscl",))
def test_gaussian_crosses_the_seam(name):
    """A bump carried across x = 0 by a uniform flow: the seam is invisible.

    The same bump carried the same distance away from the seam, rolled into place,
    must agree to round-off (translation invariance); both stay near the exact shifted
    bump, within each scheme's own smearing (linear semi-Lagrangian smears most).
    """
    n = 48
    g = MacGrid(n, 4, 4, sides="periodic", top="wall")
    x = g.centres("x")
    bump = lambda c: np.exp(-((((x - c + n / 2) % n - n / 2) / 4.0) ** 2))  # noqa: E731
    u, v, w = g.zeros("u"), g.zeros("v"), g.zeros("w")
    u[...] = 1.0

    def carry(start):
        adv = build("advection", cfg(name), grid=g, dt=0.4)
        q = np.broadcast_to(bump(start), g.shape).copy()
        out = np.empty_like(q)
        for _ in range(30):  # 12 cells
            adv.advect_scalar(g, q, u, v, w, 0.4, out)
            q, out = out, q
        return q

    across = carry(n - 6.0)  # from x = 42 across the seam to x = 6
    away = carry(18.0)  # from x = 18 to x = 30
    np.testing.assert_allclose(across, np.roll(away, -24, axis=2), atol=1e-12)
    err = np.abs(across[0, 0] - bump(6.0)).max()
    assert err < (0.3 if name == "semi_lagrangian" else 0.15), err
    start = np.broadcast_to(bump(n - 6.0), g.shape).sum()
    assert abs(across.sum() - start) < (1e-10 * start if name == "muscl" else 0.05 * start)


def test_muscl_conserves_the_total_in_a_closed_periodic_box():
    g = MacGrid(16, 12, 10, sides="periodic", top="wall")
    assert g.closed
    rng = np.random.default_rng(7)
    u, v, w = (rng.standard_normal(g.zeros(loc).shape) for loc in "uvw")
    build("pressure", {"name": "fft"}, grid=g).project(g, u, v, w, 0.1, 1.0, np.zeros(g.shape))
    adv = build("advection", {"name": "muscl"}, grid=g, dt=0.3)
    q = rng.random(g.shape)
    total = q.sum()
    out = np.empty_like(q)
    for _ in range(20):
        adv.advect_scalar(g, q, u, v, w, 0.3, out)
        q, out = out, q
    assert abs(q.sum() - total) < 1e-11 * total
    assert q.min() >= -1e-12 and q.max() <= 1.0 + 1e-12


@pytest.mark.parametrize("name", names("advection"))
def test_every_scheme_declares_or_is_refused(name):
    """A scheme that does not declare periodic sides is refused by build_run with a clear message."""
    from steamlab.core.build import check_boundaries

    cls = info("advection", name).cls
    g = MacGrid(4, 4, 4, sides="periodic")
    if "periodic" in capabilities(cls).sides:
        check_boundaries("advection", name, cls, g)
    else:
        with pytest.raises(ValueError, match="does not support grid.sides=periodic"):
            check_boundaries("advection", name, cls, g)


@pytest.mark.parametrize("name", SEMI_LAGRANGIAN_FAMILY + ("muscl",))
def test_open_sides_let_the_room_in(name):
    g = MacGrid(10, 6, 5, sides="open")
    adv = build("advection", cfg(name, backtrace="euler"), grid=g, dt=1.0)
    rng = np.random.default_rng(9)
    u, v, w = g.zeros("u"), g.zeros("v"), g.zeros("w")
    u[...] = 1.0  # one cell per step, entering at x = 0, leaving at x = Lx
    q = rng.random(g.shape) + 1.0
    out = np.empty_like(q)
    adv.advect_scalar(g, q, u, v, w, 1.0, out, inflow=0.25)
    if name == "semi_lagrangian":  # shifts exactly; the corrected schemes differ at the outflow column
        np.testing.assert_allclose(out[:, :, 1:], q[:, :, :-1], atol=1e-12)
    if name != "muscl":
        np.testing.assert_allclose(out[:, :, 0], 0.25, atol=1e-12)
    for _ in range(4 * g.nx):
        adv.advect_scalar(g, q, u, v, w, 1.0, out, inflow=0.25)
        q, out = out, q
    np.testing.assert_allclose(q, 0.25, atol=1e-6)


@pytest.mark.parametrize("name", SEMI_LAGRANGIAN_FAMILY + ("muscl",))
def test_room_value_stays_constant_in_an_open_box(name):
    g = MacGrid(12, 10, 8, sides="open")
    rng = np.random.default_rng(10)
    u, v, w = (rng.standard_normal(g.zeros(loc).shape) for loc in "uvw")
    build("pressure", {"name": "fft"}, grid=g).project(g, u, v, w, 0.1, 1.0, np.zeros(g.shape))
    adv = build("advection", cfg(name), grid=g, dt=0.3)
    q = np.full(g.shape, 0.7)
    out = np.empty_like(q)
    adv.advect_scalar(g, q, u, v, w, 0.3, out, inflow=0.7)
    np.testing.assert_allclose(out, 0.7, rtol=1e-12)
