"""Issue 7's hard cases on whole runs: each either stays bounded and keeps its water budget, or is
refused before any work with a message naming the key."""

from __future__ import annotations

import math

import numpy as np
import pytest

from steamlab.core.build import build_run
from steamlab.kernels import reductions as dg

SMALL = ["grid.shape=[14,12,16]", "run.progress=false", "render=none"]


def _run(compose, steps, extra=(), dt=None):
    run = build_run(compose(SMALL + list(extra)))
    st = run.stepper
    W0 = st.initialise()
    dt = float(run.cfg.run.dt) if dt is None else dt
    emitted = outflow = 0.0
    vmax = 0.0
    for _ in range(steps):
        rep = st.step(dt)
        emitted += rep.emitted
        outflow += rep.vapor_out + rep.droplets_out + rep.droplets_to_water
        vmax = max(vmax, dg.max_centre_speed(run.state.u, run.state.v, run.state.w))
    s = run.state
    W = dg.field_sum(s.qv) * run.grid.cell_volume + s.droplets.total_mass()
    budget = (W - W0 - emitted + outflow) / max(W0 + emitted, 1e-300)
    for k in ("T", "qv", "steam", "u", "v", "w", "p"):
        assert np.isfinite(getattr(s, k)).all(), k
    return run, vmax, budget


def test_cfl_5_with_semi_lagrangian_stays_bounded(compose):
    """dt = 5x the default: CFL about 2.5 to 5 in the plume.  Semi-Lagrangian is unconditionally
    stable: the temperature stays inside its initial range (no new extrema) and the speed bounded."""
    run, vmax, _ = _run(compose, 60, ["advection=semi_lagrangian", "run.dt=0.5", "diffusion=implicit"])
    T = run.state.T
    sc = run.cfg.scene
    lo, hi = min(sc.T_a, sc.T_bottom), max(sc.T_a, sc.T_bottom + sc.T_bottom_noise)
    # no new extrema beyond what latent heat does (evaporation cools a cell by Q x what it evaporates,
    # condensation warms it; both far below 0.01 here)
    assert T.min() >= lo - 0.01 and T.max() <= hi + 0.01, (T.min(), T.max(), lo, hi)
    assert vmax * 0.5 > 1.0  # the case is hard: displacements above a cell per step
    assert vmax < 50.0


def test_muscl_at_cfl_5_substeps(compose):
    """muscl sub-steps to its CFL bound instead of going unstable, and conserves the vapour."""
    run, vmax, budget = _run(compose, 40, ["run.dt=0.5", "diffusion=implicit"])
    assert vmax * 0.5 > 1.0
    assert abs(budget) < 1e-8, budget  # implicit diffusion: water kept to its CG tolerance


def test_explicit_diffusion_past_its_limit_substeps_or_refuses(compose):
    """D_t dt / h^2 = 3 (18 x the 1/6 limit): explicit diffusion takes 20 sub-steps and stays
    bounded (a maximum principle); with substep=false the run is refused when it is built, naming
    dt and the limit."""
    extra = ["scene.D_t=30.0", "scene.D_0=0.0", "scene.terms.particles=false"]
    run, _, _ = _run(compose, 10, extra)
    assert run.stepper.diffusion.substeps(0.1, 30.0, 1.0) == 20
    T = run.state.T
    assert T.max() <= run.cfg.scene.T_bottom + run.cfg.scene.T_bottom_noise + 1e-9
    assert T.min() >= run.cfg.scene.T_a - 1e-9
    with pytest.raises(ValueError, match="forward-Euler limit"):
        build_run(compose(SMALL + extra + ["diffusion.substep=false"]))


def test_stiff_drag_exponential_stable_explicit_refused(compose):
    """C_D dt = 10: the exponential integrator relaxes droplets to the air (bounded speeds);
    the explicit one is refused when built, naming max_kdt."""
    run, _, budget = _run(compose, 80, ["scene.C_D=100.0", "scene.beta=1.0"])
    d = run.state.droplets
    assert d.n > 0
    speed = np.sqrt(d.vx[: d.n] ** 2 + d.vy[: d.n] ** 2 + d.vz[: d.n] ** 2)
    assert np.isfinite(speed).all() and speed.max() < 10.0
    assert abs(budget) < 1e-12, budget
    with pytest.raises(ValueError, match="max_kdt"):
        build_run(compose(SMALL + ["scene.C_D=100.0", "scene.beta=1.0", "drag=explicit"]))


def test_alpha_dt_above_one_is_capped_and_conserves_water(compose):
    """alpha dt = 5: the condensed fraction is capped at 1 (docs/model.md#phase-change-rate), so vapour never
    goes negative and the budget still closes."""
    run, _, budget = _run(compose, 80, ["scene.alpha=50.0"])
    assert run.state.qv.min() >= 0.0
    assert run.state.droplets.n > 0
    assert abs(budget) < 1e-12, budget


@pytest.mark.parametrize("scene", ["fig3_3", "fig3_4"])
def test_strong_buoyancy_of_t_a_0_1_for_1000_steps(compose, scene):
    """T_a = 0.1 (Table 3.1's strong buoyancy) for 1000 steps on a small grid: the inviscid plume
    speeds up to 10-30 cells per unit time in the first few hundred steps and then stays there,
    every field finite.  Its maxima come in bursts whose timing is chaotic (a round-off change of
    the pressure solve moved one of fig3_4's from before step 500 to after it), so the test bounds
    every step's speed and compares means: the mean speed of the last 250 steps is no more than
    1.25 times that of steps 250-500 (measured over 3000 steps: block means 11 to 28, maxima
    below 35, no growth)."""
    run = build_run(compose(["grid.shape=[10,8,12]", "run.progress=false", "render=none", f"scene={scene}"]))
    st = run.stepper
    st.initialise()
    speeds = []
    for _ in range(1000):
        st.step(0.1)
        speeds.append(dg.max_centre_speed(run.state.u, run.state.v, run.state.w))
    assert all(math.isfinite(x) for x in speeds)
    assert max(speeds) < 40.0, max(speeds)  # a CFL of at most 4 at dt = 0.1
    early, late = np.mean(speeds[250:500]), np.mean(speeds[750:])
    assert late <= 1.25 * early, (early, late)  # no growth
    for k in ("T", "qv", "u", "w"):
        assert np.isfinite(getattr(run.state, k)).all()


def test_one_cell_thick_domain(compose):
    """ny = 1: a 2-D slice runs, droplets form, every field stays finite and y-independent."""
    run, _, budget = _run(compose, 80, ["grid.shape=[24,1,20]"])
    assert run.state.v.shape[1] == 2 and np.all(run.state.v == 0.0)
    assert abs(budget) < 1e-12, budget


@pytest.mark.parametrize("shape", ["[20,9,13]", "[7,15,11]"])
def test_non_cubic_grids(compose, shape):
    run, _, budget = _run(compose, 60, [f"grid.shape={shape}", "pressure=mgpcg"])
    assert abs(budget) < 1e-12, budget


def test_particle_cap_never_drops_mass(compose):
    """scene.max_particles far below what the scene makes: the condensate that finds no slot stays
    vapour (reported as capped_mass), the count never exceeds the cap and the budget closes."""
    run = build_run(compose(SMALL + ["scene.max_particles=50", "scene.particle_mass=0.01"]))
    st = run.stepper
    W0 = st.initialise()
    emitted = outflow = capped = 0.0
    for _ in range(80):
        rep = st.step(0.1)
        emitted += rep.emitted
        outflow += rep.vapor_out + rep.droplets_out + rep.droplets_to_water
        capped += rep.capped
        assert run.state.droplets.n <= 50
    s = run.state
    W = dg.field_sum(s.qv) * run.grid.cell_volume + s.droplets.total_mass()
    assert capped > 0.0
    assert abs((W - W0 - emitted + outflow) / (W0 + emitted)) < 1e-12


ZERO_SOURCES = [
    "scene.T_bottom=1.0",
    "scene.T_bottom_noise=0.0",
    "scene.qv_bottom=0.0",
    "scene.qv_bottom_noise=0.0",
    "scene.qv_ambient=0.0",
]


def test_zero_sources_nothing_happens(compose):
    """A surface at the room's temperature with no vapour: no buoyancy, no condensation, so after
    200 steps the air is still exactly at rest at T_a, dry, with no droplets."""
    run, vmax, _ = _run(compose, 200, ZERO_SOURCES)
    s, T_a = run.state, run.cfg.scene.T_a
    assert T_a == 1.0
    assert vmax == 0.0
    for k in ("u", "v", "w", "qv", "steam"):
        assert not getattr(s, k).any(), k
    assert (s.T == T_a).all()
    assert s.droplets.n == 0
