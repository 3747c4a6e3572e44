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
1674.27 extrapolated to dt -> 0 (-1.96 %, the second-order space error).  With nz = 12 as well
(1649.98 at dt -> 0), Richardson in space gives 1705.53: -0.14 % from the neutral Ra of the box's
wavelength (1707.92), inside 1 %, from the runs the other tests need anyway.

Free-slip plates (scene.walls free_slip, Setup(walls="free_slip")): the modes are sin(pi z) exactly,
and the growth rate has a closed form (Rayleigh 1916; free_slip_growth_rate).  At Ra = 2000, nz = 16,
dt = 0.05 h^2: measured 11.6962 against 11.8836 (-1.58 %; -0.75 % space, -0.83 % time), and against
the scheme's own dispersion relation, derived by hand (free_slip_discrete_growth_rate), to 3e-8.

The scenes conf/scene/rayleigh_benard_{rigid,free}.yaml are the same physics run by the stepper:
from the same state the stepper and the study (with the stepper's advection) agree bit for bit.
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
    free_slip_discrete_growth_rate,
    free_slip_growth_rate,
    free_slip_neutral,
    neutral_curve,
    onset,
    onset_dt_extrapolated,
    richardson_space,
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


@pytest.fixture(scope="module")
def nz12():
    return onset_dt_extrapolated((1600.0, 1800.0), Setup(nz=12, dt_factor=0.05))


def test_the_remaining_error_is_second_order_in_space(nz16, nz12):
    *_, rc16 = nz16
    *_, rc12 = nz12
    e12, e16 = abs(rc12 / RA_C - 1.0), abs(rc16 / RA_C - 1.0)
    order = math.log(e12 / e16) / math.log(16 / 12)
    # measured: -3.38 % at nz = 12, -1.96 % at 16 (order 1.89; 1.95 and 2.00 on to 24 and 32)
    assert rc12 < rc16 < RA_C and 1.6 < order < 2.3, (rc12, rc16, order)


def test_rigid_onset_within_1_percent_of_the_neutral_ra_of_the_box_by_richardson_in_space(nz16, nz12):
    rc0 = richardson_space({12: nz12[2], 16: nz16[2]})
    neutral = neutral_curve(math.pi)  # the box's wavelength 2.0 d: 1707.92
    # measured 1705.53 (-0.14 %); at nz = 16 alone -1.97 % (dt -> 0) or -1.20 % (dt = 0.05 h^2)
    assert abs(rc0 / neutral - 1.0) < 0.01, (rc0, neutral)
    assert rc0 == pytest.approx(1705.53, abs=2.0)
    assert richardson_space({12: 1.0, 16: 1.0}) == pytest.approx(1.0)  # constants stay constant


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


# --- free-slip plates ----------------------------------------------------------------------------

FREE = Setup(nz=16, dt_factor=0.05, walls="free_slip")


def test_the_free_slip_dispersion_relation():
    # neutral at Ra = q^6 / k^2: 8 pi^4 at k = pi; the minimum 27 pi^4 / 4 at k = pi / sqrt 2
    assert free_slip_neutral(math.pi) == pytest.approx(8 * math.pi**4)
    assert free_slip_growth_rate(8 * math.pi**4) == pytest.approx(0.0, abs=1e-12)
    kc = math.pi / math.sqrt(2)
    assert free_slip_neutral(kc) == pytest.approx(27 * math.pi**4 / 4)
    assert free_slip_neutral(0.95 * kc) > free_slip_neutral(kc) < free_slip_neutral(1.05 * kc)
    # Pr = 1: sigma = -q^2 + k sqrt(Ra) / q; any Pr: a root of (s + Pr q^2)(s + q^2) q^2 = Ra Pr k^2
    assert free_slip_growth_rate(2000.0) == pytest.approx(-2 * math.pi**2 + math.sqrt(1000.0))
    for Pr in (0.1, 0.7, 7.0):
        sg, q2 = free_slip_growth_rate(1500.0, 2.5, Pr), 2.5**2 + math.pi**2
        assert (sg + Pr * q2) * (sg + q2) * q2 == pytest.approx(1500.0 * Pr * 2.5**2, rel=1e-12)


def test_free_slip_growth_rate_within_2_percent_of_the_exact_dispersion_relation():
    rb = RayleighBenard(2000.0, FREE)
    sigma = rb.run()
    exact = free_slip_growth_rate(2000.0)
    # measured 11.6962 against 11.8836: -1.58 % (-0.75 % the stencil, -0.83 % forward Euler's splitting)
    assert abs(sigma / exact - 1.0) < 0.02, (sigma, exact)
    # the scheme's own dispersion relation, derived by hand: measured to 3e-8 (the fit of one mode)
    assert sigma == pytest.approx(free_slip_discrete_growth_rate(2000.0, FREE), rel=1e-6)
    # the plates slip: u next to them is as large as anywhere (a no-slip plate would hold it near 0)
    u = np.abs(rb.state.u)
    assert u[0].max() > 0.95 * u.max() and u[-1].max() > 0.95 * u.max()
    assert not rb.state.w[0].any() and not rb.state.w[-1].any()


def test_free_slip_with_crank_nicolson_follows_its_own_dispersion_relation():
    su = Setup(nz=8, dt_factor=0.2, walls="free_slip", diffusion={"name": "implicit", "theta": 0.5, "tol": 1e-13})
    sigma = RayleighBenard(2000.0, su).run()
    assert sigma == pytest.approx(free_slip_discrete_growth_rate(2000.0, su), rel=1e-6)


# --- the scenes are the study ----------------------------------------------------------------------


@pytest.mark.parametrize("walls", ["no_slip", "free_slip"])
def test_the_scene_run_by_the_stepper_is_the_study_bit_for_bit(compose, walls):
    """conf/scene/rayleigh_benard_{rigid,free}.yaml with the study's grid, step and Ra (Setup.scene_overrides)
    and the study's initial state: the stepper and the study (with the stepper's advection, muscl) give
    the same fields, bit for bit."""
    from steamlab.core.build import build_run

    su = Setup(nz=8, dt_factor=0.05, walls=walls, advection={"name": "muscl"})
    run = build_run(compose(su.scene_overrides(1800.0)))
    assert run.cfg.scene.walls.bottom == walls and run.cfg.scene.plates.top.T == 0.5
    rb = RayleighBenard(1800.0, su)
    rb.initialise()
    st, s = run.stepper, run.state
    st.initialise()
    s.T[...] = rb.state.T
    dt = float(run.cfg.run.dt)
    assert dt == rb.dt
    for _ in range(60):
        st.step(dt)
    rb.advance(60)
    for k in ("T", "u", "v", "w"):
        assert np.array_equal(getattr(s, k), getattr(rb.state, k)), k
    assert np.abs(s.w).max() > 1e-6  # the perturbation moved the air


# --- the validation cases (conf/validation/rayleigh_benard_*.yaml) ----------------------------------


def _scene_record(compose, name, steps):
    """The scene of validation case ``name`` at nz = 8 run by the stepper: its config and E(t)."""
    from types import SimpleNamespace

    from steamlab.core.build import build_run
    from steamlab.kernels.reductions import kinetic_energy

    cfg = compose([f"+validation={name}", "grid.shape=[16,1,8]", "grid.h=0.125", "run.dt=7.8125e-4"])
    run = build_run(cfg)
    st, s, g = run.stepper, run.state, run.grid
    st.initialise()
    dt = float(cfg.run.dt)
    t, e = np.arange(1, steps + 1) * dt, np.zeros(steps)
    for n in range(steps):
        st.step(dt)
        e[n] = kinetic_energy(s.u, s.v, s.w, g.cell_volume)
    return SimpleNamespace(cfg=cfg, diagnostics={"time_model": t, "kinetic_energy": e})


def test_the_validation_cases_measure_the_scenes(compose):
    from steamlab.studies.rayleigh_benard import Layer, validation_cases

    cases = validation_cases()
    for name in ("rayleigh_benard_free", "rayleigh_benard_rigid"):
        full = compose([f"+validation={name}"])
        layer = Layer.of(full)
        assert (layer.nz, layer.k, layer.Pr, layer.time_unit) == (16, math.pi, 1.0, 1.0)
        assert full.run.steps * full.run.dt == pytest.approx(0.45) and full.case.name == name
    assert Layer.of(compose(["+validation=rayleigh_benard_free"])).Ra == pytest.approx(2000.0)
    assert Layer.of(compose(["+validation=rayleigh_benard_rigid"])).Ra == pytest.approx(1800.0)
    # at nz = 8 (the cases run at 16): measured free-slip -2.11 % (the scene's muscl advection), the
    # rigid onset from nz = 6 and 8 and the scene's growth rate against the study's
    free = _scene_record(compose, "rayleigh_benard_free", 576)
    (check,) = cases["rayleigh_benard_free"].checks
    m, a = check.measure(free)
    assert a == pytest.approx(free_slip_growth_rate(2000.0)) and abs(m / a - 1.0) < 0.03, (m, a)
    rigid = _scene_record(compose, "rayleigh_benard_rigid", 576)
    onset_check, sigma_check = cases["rayleigh_benard_rigid"].checks
    m, a = sigma_check.measure(rigid)
    # measured 1.415 against 1.239 at nz = 8; 0.8547 against 0.8563 at nz = 16 (the case's grid): the
    # scene's muscl advection of the full T tends to the study's linearised advection with h
    assert 0.0 < m - a < 0.25, (m, a)
    m, a = onset_check.measure(rigid)
    assert a == pytest.approx(neutral_curve(math.pi)) and abs(m / a - 1.0) < 0.03, (m, a)
