"""Invariants of the whole step (all six stages together) and of the run loop."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from steamlab.core.build import build_run
from steamlab.core.loop import run_simulation

FIELDS = ("T", "qv", "steam", "p", "u", "v", "w")
SMALL = ["grid.shape=[12,10,14]", "run.progress=false"]


def snapshot(state):
    d = state.droplets
    return {k: getattr(state, k).copy() for k in FIELDS} | {
        "drops": np.stack([a[: d.n].copy() for a in (d.x, d.y, d.z, d.vx, d.vy, d.vz, d.m)])
    }


def test_dt_zero_changes_nothing(compose):
    run = build_run(compose(SMALL + ["run.dt=0.1"]))
    st = run.stepper
    st.initialise()
    for _ in range(5):  # some flow and some droplets first
        st.step(0.1)
    before = snapshot(run.state)
    st.step(0.0)
    after = snapshot(run.state)
    for k in before:
        assert np.array_equal(before[k], after[k]), k


def test_zero_sources_nothing_happens(compose):
    run = build_run(
        compose(
            SMALL + ["scene.T_bottom=1.0", "scene.T_bottom_noise=0", "scene.qv_bottom=0", "scene.qv_bottom_noise=0"]
        )
    )
    run.stepper.initialise()
    for _ in range(10):
        run.stepper.step(0.1)
    s = run.state
    assert s.droplets.n == 0
    assert not s.u.any() and not s.v.any() and not s.w.any()
    assert np.all(s.T == 1.0) and not s.qv.any()


def test_switched_off_terms_are_not_built(compose):
    cfg = compose(
        SMALL
        + [
            "scene.terms.particles=false",
            "scene.terms.confinement=false",
            "scene.terms.diffuse_temperature=false",
            "scene.terms.diffuse_vapor=false",
        ]
    )
    run = build_run(cfg)
    st = run.stepper
    assert st.droplet_physics is None and run.state.droplets.capacity == 0
    assert [type(f).__name__ for f in st.forces] == ["Buoyancy"]
    assert not st.diffuse_T and not st.diffuse_v and st.D_coeff is None
    st.initialise()
    rep = st.step(0.1)
    assert run.state.droplets.n == 0 and not run.state.steam.any()
    assert rep.diffusion_substeps == 0


def _diag(path):
    ds = xr.open_dataset(path / "diagnostics.nc")
    return ds[[v for v in ds.data_vars if not v.startswith("seconds_")]].load()


def test_same_seed_same_numbers_other_seed_differs(compose, tmp_path):
    cfg = compose(SMALL + ["run.steps=25", "output.fields_every=0"])
    run_simulation(cfg, tmp_path / "a")
    run_simulation(cfg, tmp_path / "b")
    cfg2 = compose(SMALL + ["run.steps=25", "output.fields_every=0", "seed=7"])
    run_simulation(cfg2, tmp_path / "c")
    a, b, c = (_diag(tmp_path / n) for n in "abc")
    xr.testing.assert_identical(a.drop_attrs(), b.drop_attrs())
    fa = xr.open_dataset(tmp_path / "a" / "fields.nc").load()
    fb = xr.open_dataset(tmp_path / "b" / "fields.nc").load()
    xr.testing.assert_identical(fa.drop_attrs(), fb.drop_attrs())
    assert not np.array_equal(a["vapor_mass"].values, c["vapor_mass"].values)  # another noise pattern


def test_default_scene_condenses_above_surface_and_evaporates_higher(compose, tmp_path):
    cfg = compose(["grid.shape=[24,24,24]", "run.steps=150", "run.progress=false", "output.fields_every=50"])
    res = run_simulation(cfg, tmp_path / "r")
    assert res["status"] == "completed"
    d = xr.open_dataset(tmp_path / "r" / "diagnostics.nc")
    assert d["steam_mass"][-1] > 0 and d["particle_count"][-1] > 100
    assert float(d["evaporated_mass"].sum()) > 0.0  # steam does evaporate somewhere
    f = xr.open_dataset(tmp_path / "r" / "fields.nc").isel(time=-1)
    profile = f["steam"].mean(("x_c", "y_c")).values  # horizontal mean steam per layer
    assert profile[0] == 0.0 or profile[0] < profile.max()  # not formed in the surface layer itself
    assert profile.argmax() >= 1
    assert np.all(np.isfinite(d["water_budget_error"].values))


def test_water_budget_closes_without_flow(compose, tmp_path):
    """Phase change, diffusion and the surface reset conserve water exactly; only advection drifts."""
    cfg = compose(
        [
            "grid.shape=[12,10,14]",
            "run.steps=80",
            "run.progress=false",
            "scene.k_b=0",
            "scene.T_bottom_noise=0",
            "scene.qv_ambient=0.3",
            "scene.qv_bottom=1.0",
        ]
    )
    run_simulation(cfg, tmp_path / "r")
    d = xr.open_dataset(tmp_path / "r" / "diagnostics.nc")
    assert float(d["steam_mass"][-1]) > 0  # the moist room air condenses where it is cooler than the surface
    assert float(d["max_speed"].max()) == 0.0
    assert np.abs(d["water_budget_error"].values).max() < 1e-12
    json.loads((tmp_path / "r" / "result.json").read_text())


def test_blow_up_stops_with_field_step_and_keeps_files(compose, tmp_path):
    from steamlab.core.guard import SimulationError

    cfg = compose(SMALL + ["run.steps=20", "scene.k_b=1e306", "output.fields_every=1"])
    with pytest.raises(SimulationError) as e:
        run_simulation(cfg, tmp_path / "r")
    msg = str(e.value)
    assert "step 1" in msg and "non-finite" in msg and "likely cause" in msg
    res = json.loads((tmp_path / "r" / "result.json").read_text())
    assert res["status"] == "failed" and "non-finite" in res["error"]
    d = xr.open_dataset(tmp_path / "r" / "diagnostics.nc")
    assert d.sizes["time"] <= 1  # nothing after the bad step
    xr.open_dataset(tmp_path / "r" / "fields.nc").load()


def test_rho_readings_agree_at_rho_one_and_differ_at_rho_five(compose):
    """docs/model.md#density: with rho = 1 the two readings are one computation, bit for bit; with
    rho = 5 the projection reading leaves a divergence (reported) and lifts more (forces not divided)."""
    out = {}
    for rho, reading in ((1.0, "forces"), (1.0, "projection"), (5.0, "forces"), (5.0, "projection")):
        run = build_run(compose(SMALL + [f"scene.rho={rho}", f"scene.rho_reading={reading}", "pressure=fft"]))
        run.stepper.initialise()
        for _ in range(8):
            run.stepper.step(0.1)
        out[rho, reading] = snapshot(run.state)
    for k, a in out[1.0, "forces"].items():
        assert np.array_equal(a, out[1.0, "projection"][k]), k
    from steamlab.kernels.mac import divergence_max

    div = {
        r: divergence_max(out[5.0, r]["u"], out[5.0, r]["v"], out[5.0, r]["w"], 1.0) for r in ("forces", "projection")
    }
    assert div["forces"] < 1e-10 < 1e-3 < div["projection"]
    ke = {r: float((out[5.0, r]["w"] ** 2).sum()) for r in ("forces", "projection")}
    assert ke["projection"] > 2.0 * ke["forces"]
