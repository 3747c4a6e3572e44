"""The steam-fog study (docs/studies.md#steam-fog): the mixing-line onset against Saunders' tangent
criterion, the study's composed rooms, and its collector on a tiny synthetic sweep."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml
from scipy.optimize import brentq

from steamlab.physics.saturation import buck_density, mixing_line_onset, mixing_line_supersaturation
from steamlab.physics.units import fog_room


def _tangent_onset(qs, T_w, rh, dq=None):
    """Saunders' criterion for a saturated surface: the mixing line leaves the (convex) curve into
    supersaturation once its slope (q_s(T_w) - rh q_s(T_r)) / (T_w - T_r) is below q_s'(T_w)."""
    h = 1e-4
    slope = (qs(T_w + h) - qs(T_w - h)) / (2 * h)
    return brentq(lambda d: (qs(T_w) - rh * qs(T_w - d)) / d - slope, 1e-3, 0.9 * T_w, xtol=1e-10)


@pytest.mark.parametrize("T_w", [303.15, 333.15, 353.15])
@pytest.mark.parametrize("rh", [0.0, 0.3, 0.7])
def test_onset_is_saunders_tangent_buck(T_w, rh):
    want = _tangent_onset(buck_density, T_w, rh)
    got = mixing_line_onset(T_w, buck_density(T_w), rh, law=1)
    assert got == pytest.approx(want, abs=0.01)  # the line is sampled at 4001 points
    # either side of it: the helper that the study's prediction bisects
    for d, sign in ((want - 0.05, -1), (want + 0.05, 1)):
        T_r = T_w - d
        e, _ = mixing_line_supersaturation(T_w, buck_density(T_w), T_r, rh * buck_density(T_r), 0, 0, 0, n=4001, law=1)
        assert (e > 0) == (sign > 0)


def test_onset_thesis_law_and_known_values():
    S = (600.0, 20.0, 1.2)  # fig3_*'s constants (docs/model.md#why-steam-forms)

    def qs(T):
        return S[0] * math.exp(-S[1] / (T + S[2]))

    want = _tangent_onset(qs, 2.0, 0.2)
    assert mixing_line_onset(2.0, qs(2.0), 0.2, *S, law=0, dT_max=1.9) == pytest.approx(want, rel=1e-3)
    # 60 C water, 50% room: 18.0 K (docs/studies.md#steam-fog), the warmest such room 42.1 C
    assert mixing_line_onset(333.15, buck_density(333.15), 0.5, law=1) == pytest.approx(18.03, abs=0.01)
    with pytest.raises(ValueError, match="rh_ambient"):
        mixing_line_onset(333.15, buck_density(333.15), 1.5)
    # a surface far below saturation never makes steam in a room at 1% of its vapour
    with pytest.raises(ValueError, match="makes steam"):
        mixing_line_onset(333.15, 0.01 * buck_density(333.15), 0.0, dT_max=20.0)


def test_fog_room_resolver_and_composed_study(compose):
    on = mixing_line_onset(323.15, buck_density(323.15), 0.3, law=1)
    assert fog_room(323.15, 0.3, 1.5) == pytest.approx(323.15 - on - 1.5, abs=1e-9)
    with pytest.raises(ValueError, match="relative humidity"):
        fog_room(323.15, 1.2, 0.0)
    with pytest.raises(ValueError, match="steam_fog.offset is not set"):
        fog_room(323.15, 0.3, "missing")  # a single run of the study without its swept keys
    cfg = compose(["+experiment=steam_fog", "scene.T_bottom=323.15", "+steam_fog.rh=0.3", "+steam_fog.offset=-0.5"])
    s = cfg.scene
    assert cfg.study == "steam_fog" and s.saturation == "buck" and s.T_bottom_noise == 0.0
    assert s.T_a == pytest.approx(323.15 - on + 0.5, abs=1e-9)
    assert s.qv_bottom == pytest.approx(buck_density(323.15), rel=1e-12)
    assert s.qv_ambient == pytest.approx(0.3 * buck_density(s.T_a), rel=1e-12)
    assert s.water.shape == "cylinder"


# ---- the collector on a synthetic sweep ---------------------------------------------------------

STEPS = 90
E_STEP = 1e-7  # kg emitted per step


def _job(root, name, T_w, rh, dT, fraction, burst=False):
    """One job directory as a steamlab run leaves it: overrides, config, result.json, diagnostics.nc
    (the condensed mass per step a constant ``fraction`` of the emitted, or one burst in the window's
    first half only)."""
    d = root / name
    (d / ".hydra").mkdir(parents=True)
    (d / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump([f"scene.T_bottom={T_w}", "+experiment=steam_fog"]))
    T_r = T_w - dT
    scene = dict(
        units="SI",
        saturation="buck",
        T_bottom=T_w,
        T_a=T_r,
        qv_bottom=buck_density(T_w),
        qv_ambient=rh * buck_density(T_r),
        T_bottom_noise=0.0,
        D_t=2.2e-5,
        D_0=8.53e-8,
        particle_mass=1e-11,
        S_a=1.0,
        S_b=1.0,
        S_s=0.0,
    )
    cfg = {"study": "steam_fog", "run": {"steps": STEPS}, "scene": scene}
    (d / ".hydra" / "config.yaml").write_text(yaml.safe_dump(cfg))
    (d / "result.json").write_text(json.dumps({"status": "completed", "steps_requested": STEPS}))
    cond = np.full(STEPS, fraction * E_STEP)
    if burst:
        cond[:] = 0.0
        cond[35] = 50 * E_STEP * 1e-4
    ds = xr.Dataset(
        {
            "step": ("time", np.arange(1, STEPS + 1)),
            "condensed_mass": ("time", cond),
            "water_emitted": ("time", E_STEP * np.arange(1, STEPS + 1)),
            "circulation_index": ("time", np.zeros(STEPS)),
        },
        coords={"time": 0.01 * np.arange(1, STEPS + 1)},
        attrs={"config_yaml": yaml.safe_dump(cfg)},
    )
    ds.to_netcdf(d / "diagnostics.nc")


def test_collector_brackets_the_onset(tmp_path):
    from steamlab.studies.collect import collect
    from steamlab.studies.steam_fog import window_fractions

    # window fractions by hand: 90 steps, the window steps 31-90, halves 31-60 and 61-90
    c = np.zeros(STEPS)
    c[40] = 3e-9
    c[70] = 1e-9
    w, a, b = window_fractions(c, E_STEP * np.arange(1, STEPS + 1))
    assert (w, a, b) == pytest.approx((4e-9 / 6e-6, 3e-9 / 3e-6, 1e-9 / 3e-6))

    k, n = 0, {}
    # (T_w, rh): the fraction grows as c (dT - x0)^2 past x0, the true onset of these synthetic runs
    cases = {(333.15, 0.5): 0.3, (303.15, 0.3): 2.7}  # x0 - dT*: inside 2 K, and outside
    for (T_w, rh), shift in cases.items():
        pred = mixing_line_onset(T_w, buck_density(T_w), rh, law=1)
        x0 = pred + shift
        n[(T_w, rh)] = (pred, x0)
        for off in (-1.5, -0.5, 0.5, 1.5, 2.5, 3.5):
            dT = pred + off
            f = 1e-3 * max(dT - x0, 0.0) ** 2  # dT* + 0.5: 4e-5, steam at 1e-5 and not at 1e-4
            _job(tmp_path, str(k), T_w, rh, dT, f)
            k += 1
    _job(tmp_path, str(k), 343.15, 0.7, 10.0, 0.0, burst=True)  # a burst in one half only: no steam
    table, ds = collect(tmp_path)
    text = (tmp_path / "report.md").read_text()
    assert "steam_fog" in text and "1 of 3 (T_w, RH) pass" in text
    burst = table[table["T_w"] == 343.15].iloc[0]
    assert burst["condensed_fraction_first"] > 1e-4 and burst["condensed_fraction_second"] == 0 and not burst["steam"]
    g = pd.read_csv(tmp_path / "steam_fog_onsets.csv")
    row = g[(g["T_w"] == 333.15)].iloc[0]
    pred, x0 = n[(333.15, 0.5)]
    assert row["dT_dry"] == pytest.approx(pred - 0.5) and row["dT_steam"] == pytest.approx(pred + 0.5)
    assert row["dT_onset"] == pytest.approx(pred) and bool(row["pass"])
    assert row["dT_no_condensation"] == pytest.approx(pred - 0.5)
    assert row["dT_condensation"] == pytest.approx(pred + 0.5)
    assert "With a threshold 10 times higher (0.0001): 1 of 3 pass" in text
    far = g[(g["T_w"] == 303.15)].iloc[0]
    assert far["dT_steam"] == pytest.approx(n[(303.15, 0.3)][0] + 3.5) and not bool(far["pass"])
    assert "steam" in ds.coords and "dT_predicted" in ds.coords
