"""Rayleigh–Bénard onset (issue 5, "must show" item 2), measured with steamlab's own parts.

Viscosity on (nu = kappa, Pr = 1), periodic sides, a hot rigid plate below and a cold one
above (Dirichlet plates in the diffusion plugin), buoyancy (2.3), pressure=fft; see
steamlab/rayleigh_benard.py for the set-up and the linearisation of the advection.

Resolution: nz = 16 cells across the layer, nx = 32 along x (a box of 2.0 d, one
wavelength at k = pi, whose neutral Ra is 0.01 % above the minimum), ny = 1.
Time step: dt = 0.05 h^2 = 1.95e-4 d^2/kappa (and dt / 2); 2304 steps to t = 0.45.
Growth rate: least-squares slope of ln(kinetic energy)/2 over t in [0.25, 0.45] d^2/kappa,
when the leading mode dominates (the slopes over the two halves agree to 1e-5).
Ra_c: sigma at Ra = 1600 and 1800, the zero by linear interpolation, refined by one run
at the estimate (regula falsi).  Measured: 1687.45 at dt (-1.19 %), 1680.86 at dt / 2,
1674.27 extrapolated to dt -> 0 (-1.96 %, the second-order space error).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from steamlab.studies.rayleigh_benard import (
    K_C,
    RA_C,
    RayleighBenard,
    Setup,
    neutral_curve,
    onset,
    onset_dt_extrapolated,
)

SETUP = Setup(nz=16, dt_factor=0.05, window=(0.25, 0.45))


@pytest.fixture(scope="module")
def nz16():
    return onset_dt_extrapolated((1600.0, 1800.0), SETUP)


def test_growth_rate_changes_sign_within_3_percent_of_1707_76(nz16):
    (rows, rc), (rows_half, rc_half), rc0 = nz16
    assert SETUP.cells_x == 32 and SETUP.dt == pytest.approx(0.05 / 256) and SETUP.steps == 2304
    for r in (rows, rows_half):
        sigma = dict(r)
        assert sigma[1600.0] < 0.0 < sigma[1800.0], r
    for ra_c in (rc, rc_half, rc0):
        assert abs(ra_c / RA_C - 1.0) < 0.03, (rc, rc_half, rc0)
    # the documented values (steamlab/rayleigh_benard.py); deterministic on one thread
    assert rc == pytest.approx(1687.45, abs=2.0)
    assert rc0 == pytest.approx(1674.27, abs=2.0)


def test_the_remaining_error_is_second_order_in_space(nz16):
    *_, rc16 = nz16
    *_, rc12 = onset_dt_extrapolated((1600.0, 1800.0), Setup(nz=12, dt_factor=0.05))
    e12, e16 = abs(rc12 / RA_C - 1.0), abs(rc16 / RA_C - 1.0)
    order = math.log(e12 / e16) / math.log(16 / 12)
    # measured: -3.38 % at nz = 12, -1.96 % at 16 (order 1.89; 1.95 and 2.00 on to 24 and 32)
    assert rc12 < rc16 < RA_C and 1.6 < order < 2.3, (rc12, rc16, order)


def test_crank_nicolson_diffusion_reaches_the_dt_to_0_value_directly(nz16):
    *_, rc0 = nz16
    _, rc = onset(
        (1600.0, 1800.0), Setup(nz=16, dt_factor=0.1, diffusion={"name": "implicit", "theta": 0.5, "tol": 1e-12})
    )
    # measured 1675.27 against 1674.27: forward Euler's diffusion carries the first-order time error
    assert abs(rc / rc0 - 1.0) < 1e-3, (rc, rc0)


def test_the_fit_window_sees_one_mode_and_other_pressure_solvers_agree():
    rb = RayleighBenard(1800.0, SETUP)
    sigma = rb.run()
    assert abs(rb.sigma((0.25, 0.35)) - rb.sigma((0.35, 0.45))) < 1e-4
    assert rb.sigma((0.05, 0.1)) - sigma > 0.1  # early on the decaying modes still show
    for p in ({"name": "iccg", "tol": 1e-10}, {"name": "mic0", "tol": 1e-10}):
        other = RayleighBenard(1800.0, Setup(nz=16, dt_factor=0.05, pressure=p)).run()
        assert other == pytest.approx(sigma, abs=1e-8), p


def test_registry_advection_in_the_linear_regime_matches_the_linearisation():
    lin = RayleighBenard(1800.0, SETUP).run()
    sl = RayleighBenard(
        1800.0, Setup(nz=16, dt_factor=0.05, amplitude=1e-6, advection={"name": "semi_lagrangian"})
    ).run()
    # measured -0.017, i.e. 2 in Ra (d sigma / d Ra = 0.0077): linear interpolation next to the plates
    assert abs(sl - lin) < 0.03, (sl, lin)


def test_the_conduction_state_is_steady():
    rb = RayleighBenard(1800.0, Setup(nz=16, amplitude=0.0))
    rb.initialise()
    rb.advance(300)
    s = rb.state
    assert np.array_equal(s.T, rb.conduction())  # the Dirichlet plates keep the linear profile exactly
    assert 0.5 * sum((a**2).sum() for a in (s.u, s.v, s.w)) < 1e-25  # the hydrostatic buoyancy is projected out


def test_without_buoyancy_the_temperature_mode_decays_at_kappa_pi2_plus_k2():
    rb = RayleighBenard(0.0, SETUP)
    rb.initialise()
    th0 = rb.state.T - rb.conduction()
    n = 1000
    rb.advance(n)
    th = rb.state.T - rb.conduction()
    rate = math.log(np.abs(th).max() / np.abs(th0).max()) / (n * rb.dt)
    exact = -(math.pi**2 + (2 * math.pi / 2.0) ** 2)
    # measured -19.714 against -19.739: the stencil's -pi^2 h^2 / 12 and forward Euler's + rate dt / 2
    assert abs(rate / exact - 1.0) < 3e-3, rate
    assert np.abs(th / np.abs(th).max() - th0 / np.abs(th0).max()).max() < 1e-9  # it stays one mode
    assert not rb.state.w.any()


def test_the_reference_values_from_an_independent_solve():
    assert neutral_curve(K_C) == pytest.approx(RA_C, rel=1e-5)
    at_pi = neutral_curve(math.pi)
    assert 0.0 < at_pi - RA_C < 0.3  # the 2.0 d box: 0.01 % above the minimum
    assert neutral_curve(3.0) > at_pi and neutral_curve(3.3) > RA_C
