"""The physical-units preset (scene=physical): water's saturation density against IAPWS-95,
droplets settling at Stokes' speed, and the scene's coefficients from the properties of air
and water."""

from __future__ import annotations

import math

import numpy as np
import pytest

from steamlab.core.config import ConfigError, validate
from steamlab.core.grid import MacGrid
from steamlab.core.state import Droplets
from steamlab.drag.exponential import ExponentialDrag, ExponentialParams
from steamlab.physics import units
from steamlab.physics.saturation import buck_density, buck_pressure, saturation_density_np


@pytest.mark.parametrize("T_c, reference", [(20.0, 17.3e-3), (100.0, 0.598)])
def test_saturation_density_against_the_iapws_values(T_c, reference):
    """The issue's reference values (IAPWS-95, rounded): 17.3 g/m^3 at 20 C, 0.598 kg/m^3 at 100 C."""
    rho = buck_density(T_c + 273.15)
    assert rho == pytest.approx(reference, rel=2e-3), rho


def test_saturation_density_within_0_2_percent_of_iapws95_from_0_to_100_c():
    iapws = pytest.importorskip("iapws")
    for T_c in range(1, 101, 3):
        T = T_c + 273.15
        ref = iapws.IAPWS95(T=T, x=1)
        assert buck_density(T) == pytest.approx(ref.rho, rel=2e-3), T_c
        assert buck_pressure(T) == pytest.approx(ref.P * 1e6, rel=2e-3), T_c


def test_the_ideal_gas_alone_would_miss_at_100_c():
    """The virial correction matters: p / (R_v T) is 1.6% below IAPWS at 100 C."""
    T = 373.15
    ideal = buck_pressure(T) / (461.52 * T)
    assert ideal < 0.99 * 0.598 < buck_density(T)


def test_saturation_is_increasing_and_its_numpy_twin_agrees():
    T = np.linspace(260.0, 380.0, 61)
    q = saturation_density_np(T, 1.0, 1.0, 0.0, law=1)
    assert np.all(np.diff(q) > 0)
    assert q[0] > 0 and buck_density(100.0) == 0.0
    np.testing.assert_allclose(q, [buck_density(t) for t in T], rtol=1e-14)


def test_droplets_settle_at_stokes_speed():
    """With the preset's drag rate and buoyancy-corrected gravity, a 5 um droplet in still air
    settles at Stokes' speed 2/9 (rho_w - rho_a) g r^2 / mu (3.0 mm/s), computed here from the
    constants (mu 1.81e-5 Pa s, rho_w 998.2, rho_a 1.204 kg/m^3, g 9.81 m/s^2)."""
    r = 5e-6
    stokes = 2.0 / 9.0 * (998.2 - 1.204) * 9.81 * r * r / 1.81e-5
    g = MacGrid(4, 4, 4, h=0.01)
    air = [np.zeros(s) for s in (g.shape_u, g.shape_v, g.shape_w)]
    d = Droplets(8)
    d.n = 8
    for a in (d.x, d.y, d.z):
        a[:] = 0.02
    d.vz[:] = np.linspace(-0.5, 0.5, 8)  # launched up and down
    law = ExponentialDrag(ExponentialParams())
    C_D, grav = units.stokes_rate(r), (0.0, 0.0, units.droplet_gravity())
    dt = 0.01  # C_D dt = 33: stiff, which the exponential integrator takes
    for _ in range(20):
        law.update(d, g, *air, dt, C_D, 1.0, grav)
    np.testing.assert_allclose(d.vz[: d.n], -stokes, rtol=1e-9)
    assert stokes == pytest.approx(3.0e-3, rel=0.01)
    np.testing.assert_allclose(d.vx[: d.n], 0.0, atol=1e-15)


def test_the_physical_scene_takes_its_values_from_air_and_water(compose):
    cfg = compose(["scene=physical"])
    s = cfg.scene
    assert (s.units, s.saturation, cfg.grid.h, cfg.run.dt) == ("SI", "buck", 0.01, 0.01)
    assert s.qv_bottom == pytest.approx(0.1304, rel=2e-3)  # saturated at 60 C (IAPWS: 0.13043)
    assert s.qv_ambient == pytest.approx(0.5 * 0.017314, rel=2e-3)  # 50% at 20 C
    assert s.C_D == pytest.approx(9 * 1.81e-5 / (2 * 998.2 * 25e-12))
    assert s.Q == pytest.approx(2.454e6 / (1.204 * 1005.0))
    assert s.gravity[2] == pytest.approx(-9.81 * (1 - 1.204 / 998.2))
    assert s.extinction == pytest.approx(3 * 2 / (4 * 5e-6 * 998.2))
    validate(cfg)
    # the command line still changes the cell size and the step
    assert compose(["scene=physical", "grid.h=0.005"]).grid.h == 0.005


def test_buck_refuses_temperatures_that_are_not_kelvin(compose):
    with pytest.raises(ConfigError, match="kelvin"):
        validate(compose(["scene=physical", "scene.T_a=1.0"]))
    with pytest.raises(ConfigError, match="scene.saturation"):
        validate(compose(["scene.saturation=magnus"]))


def test_a_physical_run_makes_steam_and_keeps_its_budget(compose, tmp_path):
    import xarray as xr

    from steamlab.core.loop import run_simulation

    cfg = compose(
        [
            "scene=physical",
            "grid.shape=[16,16,20]",
            "run.steps=150",
            "render=none",
            "run.progress=false",
            "output.fields_every=0",
        ]
    )
    run_simulation(cfg, tmp_path)
    with xr.open_dataset(tmp_path / "diagnostics.nc") as ds:
        assert ds["particle_count"].values[-1] > 0 and ds["steam_mass"].values[-1] > 0
        assert np.abs(ds["water_budget_error"].values).max() < 1e-10
        v = ds["max_speed"].values
        assert 0.05 < v.max() < 2.0, v.max()  # a 40 K warmer surface drives a plume of tenths of m/s
        T = ds["temperature_mean"].values
        assert 293.0 < T.min() and T.max() < 334.0
        assert (ds["steam_mass"].units, ds["max_speed"].units, ds["temperature_mean"].units, ds["time"].units) == (
            "kg",
            "m s-1",
            "K",
            "s",
        )
    with xr.open_dataset(tmp_path / "fields.nc") as f:
        assert (f["x_c"].units, f["vapor"].units, f["w"].units, f["temperature"].units) == ("m", "kg m-3", "m s-1", "K")
        assert float(f["x_c"][1] - f["x_c"][0]) == pytest.approx(0.01)
    assert math.isfinite(float(v[-1]))
