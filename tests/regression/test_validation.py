"""Validation vocabulary (docs/scenes.md#validation): initial fields, initial droplets, the kinematic
mode, and the validation collector, each against an independent value (an analytic field, exact
conservation, a closed form). Tiny grids, few steps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from steamlab.core.config import ConfigError
from steamlab.kernels import reductions as red
from steamlab.kernels.mac import divergence_max

QUIET = ["render=none", "run.progress=false", "scene.terms.emitter=false", "scene.k_b=0", "scene.epsilon=0"]


def _built(compose, *overrides):
    from steamlab.core.build import build_run

    run = build_run(compose([*QUIET, *overrides]))
    W0 = run.stepper.initialise()
    return run, W0


def test_default_scene_has_no_initial_state(compose):
    run, _ = _built(compose, "grid.shape=[8,8,8]")
    assert run.stepper.initial.empty and not run.stepper.kinematic


def test_taylor_green_is_discretely_divergence_free_and_analytic(compose):
    run, _ = _built(
        compose,
        "grid.shape=[16,4,12]",
        "grid.top=wall",
        "scene.initial.velocity.shape=taylor_green",
        "scene.initial.velocity.amplitude=2.0",
        "scene.initial.velocity.modes=[1,2]",
    )
    s, g = run.state, run.grid
    assert divergence_max(s.u, s.v, s.w, 1.0 / g.h) < 1e-13
    Lx, _, Lz = g.extent
    ka, kb = math.pi / Lx, 2 * math.pi / Lz
    x, z = g.faces("x")[None, :], g.centres("z")[:, None]
    # the face-averaged stream-function difference is U sin(ka x) cos(kb z) times sinc(kb h / 2)
    exact = 2.0 * np.sin(ka * x) * np.cos(kb * z) * math.sin(kb * g.h / 2) / (kb * g.h / 2)
    assert np.allclose(s.u[:, 1, :], exact, atol=1e-12)
    assert np.abs(s.v).max() == 0.0
    assert np.abs(s.u[:, :, 0]).max() < 1e-15 and np.abs(s.w[0]).max() < 1e-15 and np.abs(s.w[-1]).max() < 1e-15


def test_rotation_is_rigid_in_its_core_and_still_at_the_walls(compose):
    run, _ = _built(
        compose,
        "grid.shape=[20,20,2]",
        "scene.initial.velocity.shape=rotation",
        "scene.initial.velocity.plane=xy",
        "scene.initial.velocity.radius=0.3",
        "scene.initial.velocity.omega=0.5",
    )
    s, g = run.state, run.grid
    assert divergence_max(s.u, s.v, s.w, 1.0) < 1e-13
    y = g.centres("y")[:, None]
    x = g.faces("x")[None, :]
    r = np.hypot(x - 10.0, y - 10.0)
    core = r < 5.0
    assert np.allclose(s.u[0][core], (-0.5 * (y - 10.0) * np.ones_like(x))[core], atol=1e-12)  # u = -omega (y - cy)
    assert np.abs(s.u[:, :, [0, -1]]).max() == 0.0 and np.abs(s.v[:, [0, -1], :]).max() == 0.0


def test_blob_and_zalesak_are_sampled_at_centres(compose):
    run, _ = _built(
        compose,
        "grid.shape=[20,20,20]",
        "scene.T_a=1.0",
        "scene.initial.T.shape=blob",
        "scene.initial.T.amplitude=0.5",
        "scene.initial.T.radius=0.1",
        "scene.initial.qv.shape=zalesak",
        "scene.initial.qv.plane=xz",
        "scene.initial.qv.radius=0.3",
        "scene.initial.qv.slot=[0.1,0.4]",
        "scene.initial.qv.amplitude=2.0",
    )
    s = run.state
    c = np.arange(20) + 0.5
    Z, Y, X = np.meshgrid(c, c, c, indexing="ij")
    r2 = (X - 10) ** 2 + (Y - 10) ** 2 + (Z - 10) ** 2
    assert np.allclose(s.T, 1.0 + 0.5 * np.exp(-r2 / (2 * 2.0**2)), atol=1e-14)
    disk = (X - 10) ** 2 + (Z - 10) ** 2 <= 36.0
    slot = (np.abs(X - 10) <= 1.0) & (Z <= 10 - 6 + 8)
    assert np.array_equal(s.qv, np.where(disk & ~slot, 2.0, 0.0))


def test_netcdf_field_round_trip_and_shape_message(compose, tmp_path):
    import netCDF4

    path = tmp_path / "f.nc"
    data = np.random.default_rng(0).random((1, 6, 5, 4))
    with netCDF4.Dataset(path, "w") as ds:
        for d, n in zip(("time", "z_c", "y_c", "x_c"), (None, 6, 5, 4)):
            ds.createDimension(d, n)
        ds.createVariable("temperature", "f8", ("time", "z_c", "y_c", "x_c"))[:] = 1.0 + data
    common = ["scene.initial.T.shape=netcdf", f"scene.initial.T.path={path}", "scene.initial.T.variable=temperature"]
    run, _ = _built(compose, "grid.shape=[4,5,6]", *common)
    assert np.array_equal(run.state.T, 1.0 + data[0])
    with pytest.raises(ConfigError, match=r"has shape \(6, 5, 4\).*needs \(7, 5, 4\)"):
        _built(compose, "grid.shape=[4,5,7]", *common)
    with pytest.raises(ConfigError, match="scene.initial.T.variable='nope'"):
        _built(compose, "grid.shape=[4,5,6]", *common[:2], "scene.initial.T.variable=nope")


@pytest.mark.parametrize(
    "override, key",
    [
        ("scene.initial.T.shape=cube", "scene.initial.T.shape"),
        ("scene.initial.velocity.shape=blob", "scene.initial.velocity.shape"),
        ("scene.kinematic=true", "scene.kinematic"),
        ("scene.initial.qv.shape=netcdf", "scene.initial.qv.path"),
        ("+scene.droplets=[{mass: -1}]", "scene.droplets[0].mass"),
    ],
)
def test_bad_initial_config_is_refused_by_name(compose, override, key):
    from steamlab.core.build import build_run

    with pytest.raises(ConfigError, match=key.replace("[", r"\[").replace("]", r"\]")):
        build_run(compose([*QUIET, "grid.shape=[8,8,8]", override]))


def test_rotation_core_must_end_before_the_walls(compose):
    with pytest.raises(ConfigError, match="scene.initial.velocity.radius"):
        _built(
            compose,
            "grid.shape=[8,8,4]",
            "scene.initial.velocity.shape=rotation",
            "scene.initial.velocity.plane=xy",
            "scene.initial.velocity.radius=0.6",
        )


def test_kinematic_holds_the_velocity_and_conserves_the_scalar(compose):
    """Zalesak's disk turned a quarter of the way: the velocity is held bit for bit, muscl keeps the
    vapour's mass to round-off and its values in [0, 1] (TVD), and the disk's centroid turns by pi/2."""
    n, steps, dt = 24, 40, 0.1
    omega = (math.pi / 2) / (steps * dt)
    run, W0 = _built(
        compose,
        f"grid.shape=[{n},{n},2]",
        "grid.top=wall",
        "scene.terms.particles=false",
        "scene.kinematic=true",
        "scene.initial.velocity.shape=rotation",
        "scene.initial.velocity.plane=xy",
        "scene.initial.velocity.radius=0.42",
        f"scene.initial.velocity.omega={omega!r}",
        "scene.initial.qv.shape=zalesak",
        "scene.initial.qv.plane=xy",
        "scene.initial.qv.centre=[0.5,0.75,0.5]",
        "scene.initial.qv.radius=0.15",
        "scene.initial.qv.slot=[0.1,0.2]",
        "scene.initial.qv.amplitude=1.0",
    )
    s = run.state
    u0, v0, q0 = s.u.copy(), s.v.copy(), s.qv.copy()
    for _ in range(steps):
        run.stepper.step(dt)
    assert np.array_equal(s.u, u0) and np.array_equal(s.v, v0) and np.abs(s.w).max() == 0.0
    assert abs(red.field_sum(s.qv) - red.field_sum(q0)) <= 1e-12 * red.field_sum(q0)
    assert s.qv.min() >= -1e-12 and s.qv.max() <= 1.0 + 1e-12
    c = np.arange(n) + 0.5 - n / 2
    cx = (s.qv[0].sum(0) * c).sum() / s.qv[0].sum()
    cy = (s.qv[0].sum(1) * c).sum() / s.qv[0].sum()
    cy0 = (q0[0].sum(1) * c).sum() / q0[0].sum()
    assert math.atan2(cy, cx) == pytest.approx(math.atan2(cy0, 0.0) + math.pi / 2, abs=0.05)


def test_initial_droplets_settle_at_the_drag_laws_terminal_velocity(compose):
    """A block of droplets in still air: the water W0 counts them, and each settles at the speed where
    drag balances gravity, C_D |v|^beta = |g| (docs/model.md#drag-sign), from the closed form."""
    C_D, beta, g = 2.0, 1.3, 0.05
    run, W0 = _built(
        compose,
        "grid.shape=[6,6,12]",
        "grid.top=wall",
        f"scene.C_D={C_D}",
        f"scene.beta={beta}",
        f"scene.gravity=[0,0,{-g}]",
        "scene.alpha=0",
        "+scene.droplets=[{position: [0.5, 0.5, 0.8], mass: 0.02, count: [2, 2, 2], size: [0.5, 0.5, 0.1]}]",
    )
    d = run.state.droplets
    assert d.n == 8 and W0 == pytest.approx(8 * 0.02, rel=1e-15)
    assert np.allclose(np.sort(d.x[:8]), np.repeat([2.25, 3.75], 4))  # the centres of a 2-grid over 3 cells
    for _ in range(200):
        run.stepper.step(0.1)
    terminal = -((g / C_D) ** (1.0 / beta))
    assert np.allclose(d.vz[: d.n], terminal, rtol=1e-6) and d.n == 8
    assert np.abs(d.vx[: d.n]).max() == 0.0


def test_droplets_beyond_capacity_or_outside_are_refused(compose):
    with pytest.raises(ConfigError, match="capacity"):
        _built(compose, "grid.shape=[6,6,6]", "scene.max_particles=3", "+scene.droplets=[{count: [2, 2, 1]}]")
    with pytest.raises(ConfigError, match=r"scene.droplets\[0\]"):
        _built(compose, "grid.shape=[6,6,6]", "+scene.droplets=[{position: [0.5, 0.5, 1.0]}]")


def _job(compose, sweep, name, overrides):
    """One job of a hand-made sweep: the run, and the .hydra files steamlab-collect reads."""
    import yaml
    from omegaconf import OmegaConf

    from steamlab.api import run

    cfg = compose(["+experiment=validation", *overrides, "run.progress=false"])
    out = sweep / name
    run(cfg, out)
    (out / ".hydra").mkdir()
    (out / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(list(overrides)))
    (out / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))


def test_validation_collector_reports_each_check(compose, tmp_path):
    """steamlab-collect on three tiny cases: the settling droplets and the blob pass (terminal velocity
    to 1e-6, the saturation adjustment to 1%, water and heat to round-off); Zalesak's disk on 12 x 12
    cells a quarter turn misses its 100^2 tolerance and is reported as a failure, with its grid."""
    from steamlab.studies.collect import collect

    sweep = tmp_path / "sweep"
    _job(
        compose,
        sweep,
        "0",
        ["+validation=settling", "grid.shape=[4,4,8]", "run.steps=150", "output.checkpoint_every=150"],
    )
    _job(compose, sweep, "1", ["+validation=blob", "grid.shape=[8,8,8]", "run.steps=12"])
    _job(compose, sweep, "2", ["+validation=zalesak", "grid.shape=[12,12,2]", "run.steps=150"])
    table, _ = collect(sweep)
    text = (sweep / "report.md").read_text()
    assert list(table["passed"]) == [True, True, False]
    assert list(table["case"]) == ["settling", "blob", "zalesak"]
    assert "| settling | 4x4x8 | mean vertical droplet velocity | -0.05857 | -0.05857 |" in text
    assert "| zalesak | 12x12x2 | L1 error against the exact disk |" in text and "FAIL" in text
    assert "2 of 3 cases pass every check; failing: zalesak." in text
