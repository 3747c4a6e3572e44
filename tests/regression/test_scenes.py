"""Scenes carry Table 3.1 exactly, and their open values make steam (docs/model.md#why-steam-forms)."""

from __future__ import annotations

import numpy as np
import pytest

from steamlab.physics.saturation import mixing_line_supersaturation, saturation_density_np

# Table 3.1 of the thesis, as printed (docs/model.md#table-3-1)
TABLE_3_1 = {
    "fig3_1": dict(
        rho=1.0, k_b=1.5, T_a=1.0, C_D=0.07, beta=1.3, T_bottom=2.0, qv_bottom=0.5, qv_bottom_noise=1.0, noise="perlin"
    ),
    "fig3_2": dict(
        rho=5.0, k_b=1.5, T_a=1.0, C_D=0.07, beta=1.3, T_bottom=2.0, qv_bottom=0.5, qv_bottom_noise=1.0, noise="perlin"
    ),
    "fig3_3": dict(
        rho=1.0, k_b=1.5, T_a=0.1, C_D=0.07, beta=1.3, T_bottom=2.0, qv_bottom=1.5, qv_bottom_noise=1.0, noise="perlin"
    ),
    "fig3_4": dict(
        rho=1.0, k_b=1.5, T_a=0.1, C_D=0.07, beta=0.07, T_bottom=2.0, qv_bottom=0.5, qv_bottom_noise=1.0, noise="none"
    ),
}


@pytest.mark.parametrize("scene", sorted(TABLE_3_1))
def test_scene_carries_table_3_1(compose, scene):
    cfg = compose([f"scene={scene}"])
    for key, value in TABLE_3_1[scene].items():
        if key == "noise":
            assert cfg.noise.name == value
        else:
            assert cfg.scene[key] == value, (scene, key)
    assert cfg.grid.shape == [32, 32, 32]


def test_corrected_fig3_4_differs_only_in_beta(compose):
    a = compose(["scene=fig3_4"]).scene
    b = compose(["scene=fig3_4_corrected"]).scene
    diff = {k for k in a if k not in ("name", "description") and a[k] != b[k]}
    assert diff == {"beta"} and b.beta == 1.3


@pytest.mark.parametrize("scene", sorted(TABLE_3_1))
def test_mixing_line_is_supersaturated(compose, scene):
    s = compose([f"scene={scene}"]).scene
    if scene in ("fig3_1", "fig3_2"):  # the surface itself under-saturated for every noise value:
        for n in (0.0, 0.5, 1.0):  # steam forms above it, by mixing (fig3_3's 1.5 + 1.0 n cannot be)
            T, q = s.T_bottom + s.T_bottom_noise * n, s.qv_bottom + s.qv_bottom_noise * n
            assert q < saturation_density_np(T, s.S_a, s.S_b, s.S_s)
    T, q = s.T_bottom + 0.5 * s.T_bottom_noise, s.qv_bottom + 0.5 * s.qv_bottom_noise
    peak, lam = mixing_line_supersaturation(T, q, s.T_a, s.qv_ambient, s.S_a, s.S_b, s.S_s)
    assert peak > 0.05 and 0.0 < lam < 1.0


def test_room_air_lets_diluted_steam_evaporate(compose):
    s = compose(["scene=fig3_1"]).scene
    # at a mixing fraction of 5% the air is under-saturated: steam evaporates higher up
    T, q = s.T_a + 0.05 * (s.T_bottom - s.T_a), s.qv_ambient + 0.05 * (s.qv_bottom + 0.5 * s.qv_bottom_noise)
    assert q < saturation_density_np(T, s.S_a, s.S_b, s.S_s)


def _scene_files():
    from importlib.resources import files

    return sorted(p.name[:-5] for p in (files("steamlab.conf") / "scene").iterdir() if p.name.endswith(".yaml"))


def test_every_scene_file_is_found():
    assert {"fig3_1", "fig3_2", "fig3_3", "fig3_4", "physical", "teacup", "onsen"} <= set(_scene_files())


@pytest.mark.parametrize("scene", _scene_files())
def test_every_scene_runs_and_keeps_its_water(compose, scene):
    """Each scene file (a new one is picked up by its name) builds with its own plugins, runs 40
    steps on a small grid with finite fields, makes vapour move and closes its water budget."""
    from steamlab.core.build import build_run
    from steamlab.kernels import reductions as dg

    run = build_run(compose([f"scene={scene}", "grid.shape=[16,12,16]", "render=none", "run.progress=false"]))
    st, s = run.stepper, run.state
    W0 = st.initialise()
    emitted = outflow = 0.0
    for _ in range(40):
        rep = st.step(float(run.cfg.run.dt))
        emitted += rep.emitted
        outflow += rep.vapor_out + rep.droplets_out + rep.droplets_to_water
    for k in ("T", "qv", "steam", "u", "v", "w", "p"):
        assert np.isfinite(getattr(s, k)).all(), k
    assert dg.max_centre_speed(s.u, s.v, s.w) > 0
    W = dg.field_sum(s.qv) * run.grid.cell_volume + s.droplets.total_mass()
    assert abs(W - W0 - emitted + outflow) / (W0 + emitted) < 1e-10
