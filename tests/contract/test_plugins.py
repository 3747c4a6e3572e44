"""Contract tests driven by the registry: every registered plugin of a kind obeys its kind's contract.

A new plugin is picked up here by registering it; nothing in this file names plugins.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import steamlab
from steamlab.core.grid import MacGrid
from steamlab.core.registry import KINDS, OPTIONAL_KINDS, build, info, names
from steamlab.core.state import Droplets

CONF = Path(steamlab.__file__).resolve().parent.parent / "conf"
GRID = MacGrid(10, 8, 12)


def plugins(kind):
    return [pytest.param(n, id=f"{kind}={n}") for n in names(kind)]


def default_cfg(kind, name):
    return {
        f.name: f.default for f in dataclasses.fields(info(kind, name).params) if f.default is not dataclasses.MISSING
    }


@pytest.mark.parametrize("kind", KINDS)
def test_every_plugin_has_a_config_file_with_its_schema(kind, compose):
    assert names(kind), kind
    for name in names(kind):
        cfg = compose([f"{'+' if kind in OPTIONAL_KINDS else ''}{kind}={name}"])
        assert cfg[kind].name == name
        # the schema types the file: all of the dataclass's fields are present
        assert set(cfg[kind].keys()) == {f.name for f in dataclasses.fields(info(kind, name).params)}


def random_velocity(rng, grid):
    return tuple(rng.standard_normal(grid.zeros(loc).shape) for loc in "uvw")


@pytest.mark.parametrize("name", plugins("advection"))
def test_advection_dt0_zero_velocity_and_constants(name):
    adv = build("advection", default_cfg("advection", name), grid=GRID, dt=0.1)
    rng = np.random.default_rng(1)
    q = rng.random(GRID.shape)
    u, v, w = random_velocity(rng, GRID)
    out = np.empty_like(q)
    adv.advect_scalar(GRID, q, u, v, w, 0.0, out)
    assert np.array_equal(out, q)
    z = [np.zeros_like(a) for a in (u, v, w)]
    adv.advect_scalar(GRID, q, *z, 0.7, out)
    assert np.array_equal(out, q)
    c = np.full(GRID.shape, 3.25)  # in the projected (divergence-free) flow a scheme is given
    from steamlab.pressure.fft import FftParams, FftSolver

    FftSolver(FftParams(), grid=GRID).project(GRID, u, v, w, 0.1, 1.0, np.zeros(GRID.shape))
    adv.advect_scalar(GRID, c, u, v, w, 0.7, out)
    np.testing.assert_allclose(out, 3.25, rtol=0, atol=1e-13)
    outs = [np.empty_like(a) for a in (u, v, w)]
    adv.advect_velocity(GRID, u, v, w, 0.0, *outs)
    for a, b in zip((u, v, w), outs):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("name", plugins("diffusion"))
def test_diffusion_constants_stay_and_mass_is_kept(name):
    d = build("diffusion", default_cfg("diffusion", name), grid=GRID, dt=0.1)
    out = np.empty(GRID.shape)
    c = np.full(GRID.shape, 1.5)
    d.diffuse(GRID, c, 0.1, 0.1, out)
    np.testing.assert_allclose(out, 1.5, rtol=0, atol=1e-14)
    q = np.random.default_rng(2).random(GRID.shape)
    d.diffuse(GRID, q, 0.0, 0.1, out)
    assert np.array_equal(out, q)
    d.diffuse(GRID, q, 0.1, 0.0, out)
    assert np.array_equal(out, q)
    d.diffuse(GRID, q, 0.05 * (1 + q), 0.1, out)
    tol = max(1e-12, 10 * getattr(d.params, "tol", 0.0))  # an iterative solve conserves to its tolerance
    assert abs(out.sum() - q.sum()) <= tol * q.sum()


@pytest.mark.parametrize("name", plugins("pressure"))
@pytest.mark.parametrize("rho", [1.0, 5.0])
def test_projection_is_divergence_free(name, rho):
    from steamlab.kernels.mac import divergence_max

    cfg = default_cfg("pressure", name)
    if "tol" in cfg:  # iterative solvers; an exact one has no tolerance
        cfg["tol"] = 1e-9
    ps = build("pressure", cfg, grid=GRID, dt=0.1)
    u, v, w = random_velocity(np.random.default_rng(3), GRID)
    p = np.zeros(GRID.shape)
    stats = ps.project(GRID, u, v, w, 0.1, rho, p)
    assert stats.converged and stats.residual <= 1e-9
    assert divergence_max(u, v, w, 1.0) < 1e-6
    assert np.all(u[:, :, 0] == 0) and np.all(u[:, :, -1] == 0) and np.all(w[0] == 0)


@pytest.mark.parametrize("name", plugins("pressure"))
def test_projection_of_zero_velocity_changes_nothing(name):
    ps = build("pressure", default_cfg("pressure", name), grid=GRID, dt=0.1)
    u, v, w = (GRID.zeros(loc) for loc in "uvw")
    p = np.zeros(GRID.shape)
    stats = ps.project(GRID, u, v, w, 0.1, 1.0, p)
    assert stats.iterations == 0
    assert not u.any() and not v.any() and not w.any() and not p.any()


@pytest.mark.parametrize("name", plugins("noise"))
def test_noise_is_in_unit_interval_and_deterministic(name):
    x, y = np.meshgrid(np.arange(20) + 0.5, np.arange(16) + 0.5)
    a, b = np.empty_like(x), np.empty_like(x)
    build("noise", default_cfg("noise", name), seed=4).sample(x, y, 0.0, a)
    build("noise", default_cfg("noise", name), seed=4).sample(x, y, 0.0, b)
    assert np.array_equal(a, b)
    assert a.min() >= 0.0 and a.max() <= 1.0


@pytest.mark.parametrize("name", plugins("drag"))
def test_drag_dt0_changes_nothing_and_air_speed_is_kept(name):
    law = build("drag", default_cfg("drag", name), dt=0.1, C_D=0.07, beta=1.0)
    d = Droplets(50)
    d.n = 40
    rng = np.random.default_rng(5)
    d.x[:] = rng.random(50) * GRID.nx
    d.y[:] = rng.random(50) * GRID.ny
    d.z[:] = rng.random(50) * GRID.nz
    d.vx[:], d.vy[:], d.vz[:] = rng.standard_normal((3, 50))
    d.m[:] = 1.0
    u, v, w = (np.full(GRID.zeros(loc).shape, c) for loc, c in zip("uvw", (0.3, -0.2, 0.5)))
    before = [a.copy() for a in (d.vx, d.vy, d.vz)]
    law.update(d, GRID, u, v, w, 0.0, 0.07, 1.0, (0.0, 0.0, -0.1))
    for a, b in zip(before, (d.vx, d.vy, d.vz)):
        assert np.array_equal(a, b)
    # a droplet moving with the air, without gravity, keeps moving with it
    d.vx[:], d.vy[:], d.vz[:] = 0.3, -0.2, 0.5
    law.update(d, GRID, u, v, w, 0.1, 0.07, 1.0, (0.0, 0.0, 0.0))
    np.testing.assert_allclose(d.vx[:40], 0.3, atol=1e-14)
    np.testing.assert_allclose(d.vz[:40], 0.5, atol=1e-14)


@pytest.mark.parametrize("kind", KINDS)
def test_every_plugin_has_its_kinds_interface_and_capabilities(kind):
    from steamlab.core import protocols

    interface = {
        "advection": protocols.Advector,
        "diffusion": protocols.Diffuser,
        "pressure": protocols.PressureSolver,
        "noise": protocols.Noise,
        "drag": protocols.DragLaw,
        "render": protocols.Renderer,
        "objective": protocols.Objective,
    }[kind]
    for name in names(kind):
        plugin = build(kind, default_cfg(kind, name), grid=GRID, dt=0.1)
        assert isinstance(plugin, interface), (kind, name)
        assert protocols.capabilities(plugin) == protocols.capabilities(type(plugin))


def test_capabilities_fall_back_to_the_legacy_attributes_then_the_defaults():
    from steamlab.core.protocols import Capabilities, capabilities

    class Legacy:
        SIDES = ["wall", "periodic"]
        SOLIDS = True

    class Declared(Legacy):
        CAPABILITIES = Capabilities(tops=("open", "wall"), conservative=True)

    assert capabilities(object) == Capabilities()
    assert capabilities(Legacy()) == Capabilities(sides=("wall", "periodic"), solids=True)
    assert capabilities(Declared) == Capabilities(tops=("open", "wall"), conservative=True)


def test_an_alias_selects_its_plugin_and_is_not_one_of_its_own():
    """A registry alias (a plugin's old name) builds that plugin, and is counted nowhere as a plugin."""
    from steamlab.core.registry import PluginError, alias, aliases, register

    for kind in KINDS:
        for old, name in aliases(kind).items():
            assert old not in names(kind) and name in names(kind)
            assert info(kind, old) is info(kind, name)
            assert type(build(kind, {**default_cfg(kind, name), "name": old}, grid=GRID)) is info(kind, name).cls
    assert aliases("pressure") == {"masked_iccg": "masked_mic0"}
    with pytest.raises(PluginError, match="is a registered plugin"):
        alias("pressure", "iccg")(info("pressure", "mgpcg").cls)
    with pytest.raises(PluginError, match="already an alias"):
        register("pressure", "masked_iccg", info("pressure", "masked_mic0").params)(type("Other", (), {}))


def test_unknown_plugin_lists_the_valid_ones():
    from steamlab.core.registry import PluginError

    with pytest.raises(PluginError, match="iccg"):
        build("pressure", {"name": "nope"})
    with pytest.raises(PluginError, match="allowed"):
        build("pressure", {"name": "iccg", "tolerance": 1.0})
