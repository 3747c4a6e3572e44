"""``run.precision``: float32 fields and droplets are a config choice that changes only round-off."""

from __future__ import annotations

import numpy as np
import pytest

from steamlab.core.build import build_run
from steamlab.kernels import reductions as dg

SMALL = ["grid.shape=[16,16,20]", "run.progress=false", "render=none"]
FIELDS = ("T", "qv", "steam", "p", "u", "v", "w")


def _run(compose, precision, steps, extra=()):
    run = build_run(compose(SMALL + [f"run.precision={precision}", *extra]))
    st = run.stepper
    st.initialise()
    for _ in range(steps):
        st.step(0.1)
    return run


@pytest.mark.parametrize("advection", ["muscl", "semi_lagrangian", "maccormack"])
def test_float32_follows_float64(compose, advection):
    """80 steps of fig3_1 in float32 and in float64: the state is float32 throughout, and the
    temperature, the velocity and the droplet count agree to float32 round-off grown by the
    flow (the plume is the same; chaos has not set in by step 80)."""
    a = _run(compose, "float64", 80, [f"advection={advection}"])
    b = _run(compose, "float32", 80, [f"advection={advection}"])
    for k in FIELDS:
        assert getattr(b.state, k).dtype == np.float32, k
        assert getattr(a.state, k).dtype == np.float64, k
    assert b.state.droplets.x.dtype == np.float32
    for k in ("T", "w"):
        x, y = getattr(a.state, k), getattr(b.state, k).astype(np.float64)
        scale = np.abs(x).max()
        assert scale > 0
        assert np.abs(x - y).max() < 3e-3 * scale, (k, np.abs(x - y).max(), scale)
    na, nb = a.state.droplets.n, b.state.droplets.n
    assert na > 30
    assert abs(na - nb) <= 0.02 * na, (na, nb)
    va, vb = dg.air_vapor(a.state.qv), dg.air_vapor(b.state.qv)
    assert abs(va - vb) < 1e-4 * abs(va)


def test_float32_dt_zero_changes_nothing(compose):
    run = _run(compose, "float32", 20)
    before = {k: getattr(run.state, k).copy() for k in FIELDS}
    run.stepper.step(0.0)
    for k in FIELDS:
        assert np.array_equal(before[k], getattr(run.state, k)), k


def test_float32_projection_is_divergence_free(compose):
    """The solvers work in float64 on float32 fields: the divergence left is float32 round-off."""
    from steamlab.kernels.mac import divergence_max

    for pressure in ("fft", "mgpcg"):
        run = _run(compose, "float32", 30, [f"pressure={pressure}"])
        s = run.state
        rng = np.random.default_rng(0)
        for c in (s.u, s.v, s.w):
            c += rng.standard_normal(c.shape).astype(np.float32)
        st = run.stepper.pressure.project(run.grid, s.u, s.v, s.w, 0.1, 1.0, s.p)
        assert st.converged
        d = divergence_max(s.u.astype(np.float64), s.v.astype(np.float64), s.w.astype(np.float64), 1.0)
        assert d < 1e-4, (pressure, d)
