"""The onset rule and the claim evaluator on sweeps whose answers are known by construction."""

from __future__ import annotations

import numpy as np
import xarray as xr

from steamlab.studies.claims import Claim, evaluate, onset_step, window_mean


def test_onset_is_the_first_step_of_a_long_enough_streak():
    steps = np.arange(1, 101)
    ci = np.zeros(100)
    ci[10:15] = 0.2  # a blip: too short
    ci[40:] = 0.1  # the roll from step 41 on
    assert onset_step(ci, steps) == 41.0
    assert np.isnan(onset_step(np.zeros(100), steps))
    ci2 = np.zeros(100)
    ci2[80:] = 0.1  # 20 steps above: one short of the rule's 21
    assert np.isnan(onset_step(ci2, steps))


def sweep(values: dict[str, list[float]]) -> xr.Dataset:
    """A fake sweep: steam_mass constant in time per run, scenes x seeds."""
    scenes, seeds, data = [], [], []
    for scene, vals in values.items():
        for s, v in enumerate(vals):
            scenes.append(scene)
            seeds.append(s)
            data.append(np.full(50, v))
    runs = [str(i) for i in range(len(data))]
    ds = xr.Dataset(
        {"steam_mass": (("run", "step"), np.array(data))},
        coords={
            "run": runs,
            "step": np.arange(1, 51),
            "scene": ("run", scenes),
            "seed": ("run", seeds),
            "status": ("run", ["completed"] * len(runs)),
        },
    )
    return ds


def claim():
    return [
        Claim(
            "more",
            "a makes more steam than b",
            "steam_mass",
            lambda ds: window_mean(ds, "steam_mass", 10, 50),
            "a",
            ">",
            "b",
        )
    ]


def test_claim_passes_when_it_holds_for_the_mean_and_most_seeds():
    ds = sweep({"a": [2.0, 3.0, 2.5, 2.2, 2.9], "b": [1.0, 1.5, 1.2, 1.1, 3.5]})
    (r,) = evaluate(ds, claim())
    assert r["share"] == 0.8 and r["pass"]


def test_claim_fails_on_one_lucky_seed():
    ds = sweep({"a": [2.0, 0.5, 0.6, 0.7, 0.8], "b": [1.0, 1.0, 1.0, 1.0, 1.0]})
    (r,) = evaluate(ds, claim())
    assert r["share"] == 0.2 and not r["pass"]


def test_failed_runs_are_left_out():
    ds = sweep({"a": [2.0, 2.0], "b": [1.0, 9.0]})
    ds = ds.assign_coords(status=("run", ["completed", "completed", "completed", "failed"]))
    (r,) = evaluate(ds, claim())
    assert r["seeds"] == 1 and r["pass"]


def test_report_splits_a_sweep_over_the_rho_reading(monkeypatch):
    """A sweep over scene.rho_reading is reported per reading, and the summary names the reading
    under which each claim holds (here: only 'projection' makes a more than b)."""
    from steamlab.studies import claims as cl

    forces = sweep({"a": [1.0, 1.1, 0.9, 1.0, 1.2], "b": [2.0, 2.1, 1.9, 2.2, 2.0]})
    proj = sweep({"a": [3.0, 3.1, 2.9, 3.3, 3.2], "b": [2.0, 2.1, 1.9, 2.2, 2.0]})
    ds = xr.concat([forces, proj.assign_coords(run=[f"p{r}" for r in proj["run"].values])], dim="run")
    ds = ds.assign_coords(scene_rho_reading=("run", ["forces"] * 10 + ["projection"] * 10))
    ds["scene_rho_reading"].attrs["override_key"] = "scene.rho_reading"
    monkeypatch.setitem(cl.CLAIMS, "toy", claim)
    text = cl.report("toy", ds)
    assert "## scene.rho_reading=forces" in text and "## scene.rho_reading=projection" in text
    summary = text.split("reproduces each claim")[1]
    assert "| a makes more steam than b | FAIL | PASS | projection |" in summary
    assert "a: 3.1" in text.split("## scene.rho_reading=projection")[1]  # the projection runs' own values
