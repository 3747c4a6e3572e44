"""Objectives (+objective=NAME, docs/tuning.md#objectives): a run scored against a reference run or
target values, checked against losses and measures computed here from the files, independently."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from steamlab.objective.measures import onset_time, plume_height, relative_rms

BASE = ["grid.shape=[16,16,16]", "run.steps=150", "output.fields_every=50", "render=none", "run.progress=false"]


def _run(tmp, name, *extra):
    from steamlab.api import compose, run

    out = tmp / name
    run(compose([*BASE, *extra]), out)
    return out


def _result(run_dir):
    return json.loads((run_dir / "result.json").read_text())


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The reference (scene.k_b = 1.5), and runs scored against it: itself, k_b 1.45 and 1.2."""
    tmp = tmp_path_factory.mktemp("objective")
    ref = _run(tmp, "ref")
    obj = ["+objective=reference", f"objective.target={ref}"]
    return {
        "ref": ref,
        "same": _run(tmp, "same", *obj),
        "near": _run(tmp, "near", *obj, "scene.k_b=1.45"),
        "far": _run(tmp, "far", *obj, "scene.k_b=1.2"),
        "weighted": _run(
            tmp, "weighted", *obj, "scene.k_b=1.2", "objective.weight_mass=3", "objective.weight_profile=0"
        ),
    }


def test_a_run_against_itself_scores_zero_and_the_loss_grows_with_the_parameter_distance(runs):
    same, near, far = (_result(runs[k]) for k in ("same", "near", "far"))
    assert same["loss"] == 0.0 and all(v == 0.0 for v in same["objective"]["terms"].values())
    assert set(same["objective"]["terms"]) == {"profile", "width", "onset", "mass"}
    assert 0.0 < near["loss"] < far["loss"]


def test_the_reference_terms_equal_an_independent_computation_from_the_files(runs):
    ref, far = runs["ref"], runs["far"]
    terms = _result(far)["objective"]["terms"]
    with xr.open_dataset(ref / "diagnostics.nc") as a, xr.open_dataset(far / "diagnostics.nc") as b:
        ma, mb = a["steam_mass"].values, b["steam_mass"].values  # same dt: the same steps
        ra, rb = a["steam_radius"].values, b["steam_radius"].values
        t = a["time"].values
    assert terms["mass"] == pytest.approx(np.sqrt(np.mean((mb - ma) ** 2) / np.mean(ma**2)), rel=1e-12)
    assert terms["width"] == pytest.approx(np.linalg.norm(rb - ra) / np.linalg.norm(ra), rel=1e-12)
    with xr.open_dataset(ref / "fields.nc") as a, xr.open_dataset(far / "fields.nc") as b:
        assert list(a["step"].values) == [0, 50, 100, 150]
        pa = a["steam"].values[1:].astype(np.float64).mean(axis=(2, 3))
        pb = b["steam"].values[1:].astype(np.float64).mean(axis=(2, 3))
    assert terms["profile"] == pytest.approx(np.linalg.norm(pb - pa) / np.linalg.norm(pa), rel=1e-9)
    # onset: the first step where the steam mass reaches a tenth of the reference's largest, by bisection of
    # the piecewise-linear mass
    thr = 0.1 * ma.max()

    def first_crossing(m):
        i = int(np.argmax(m >= thr))
        lo, hi = t[i - 1], t[i]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if np.interp(mid, t, m) >= thr:
                hi = mid
            else:
                lo = mid
        return hi

    assert terms["onset"] == pytest.approx(abs(first_crossing(mb) - first_crossing(ma)) / t[-1], abs=1e-9)


def test_the_loss_is_the_weighted_sum_of_the_terms(runs):
    far, weighted = _result(runs["far"]), _result(runs["weighted"])
    t = far["objective"]["terms"]
    assert weighted["objective"]["terms"] == pytest.approx(t, rel=1e-12)  # the same run, other weights
    assert weighted["loss"] == pytest.approx(3 * t["mass"] + t["width"] + t["onset"], rel=1e-12)
    assert far["loss"] == pytest.approx(sum(t.values()), rel=1e-12)


def test_targets_score_the_measures_as_computed_here(runs, tmp_path):
    from steamlab.api import compose
    from steamlab.core.registry import build

    ref = runs["ref"]
    with xr.open_dataset(ref / "diagnostics.nc") as d:
        mass = float(d["steam_mass"].values[-10:].mean())  # objective.window=10: the last 10 steps
        radius = float(d["steam_radius"].values[-10:].mean())
    with xr.open_dataset(ref / "fields.nc") as f:
        col = f["steam"].values[-1].astype(np.float64).mean(axis=(1, 2))
        z = f["z_c"].values
    # the plume height by bisection on the piecewise-constant column (layers of thickness 1 from z = 0)
    lo, hi = 0.0, float(len(col))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        k = int(mid)
        below = col[:k].sum() + (mid - k) * (col[k] if k < len(col) else 0.0)
        lo, hi = (mid, hi) if below < 0.9 * col.sum() else (lo, mid)
    height = hi
    assert z[0] == 0.5 and 0.0 < height < len(col)
    cfg = compose(
        [
            *BASE,
            "+objective=targets",
            f"+objective.values.steam_mass={2 * mass}",
            f"+objective.values.steam_radius={2 * radius}",
            f"+objective.values.plume_height={2 * height}",
            "objective.window=10",
        ]
    )
    obj = build("objective", cfg.objective, steps=150)
    obj.check()
    score = obj.score(ref)
    assert score["measures"]["steam_mass"] == pytest.approx(mass, rel=1e-12)
    assert score["measures"]["steam_radius"] == pytest.approx(radius, rel=1e-12)
    assert score["measures"]["plume_height"] == pytest.approx(height, rel=1e-9)
    # ((m - 2m) / |2m|)^2 = 1/4 for each of the three
    assert score["terms"] == pytest.approx({"steam_mass": 0.25, "steam_radius": 0.25, "plume_height": 0.25}, rel=1e-9)
    assert score["loss"] == pytest.approx(0.75, rel=1e-9)


def test_measures_on_known_series():
    t = np.arange(1.0, 11.0)
    assert onset_time(t, t, 3.5) == pytest.approx(3.5)
    assert onset_time(t, t, 0.5) == 1.0  # reached at the first record
    assert onset_time(t, t, 99.0) == 10.0  # never: the end
    z = np.arange(8) + 0.5
    assert plume_height(z, np.ones(8), 0.9) == pytest.approx(7.2)
    assert plume_height(z, np.eye(8)[3], 0.25) == pytest.approx(3.25)
    assert plume_height(z, np.zeros(8), 0.9) == 0.0
    assert relative_rms(np.array([1.0, 1.0]), np.array([2.0, 2.0])) == pytest.approx(0.5)


@pytest.mark.parametrize(
    "extra, key",
    [
        (["objective.target=/nonexistent/run"], "objective.target"),
        (["run.steps=100"], "run.steps"),
        (["output.fields_every=40"], "output.fields_every"),
        (["objective.onset_fraction=1.5"], "objective.onset_fraction"),
        (["objective.weight_mass=-1"], "objective.weight_profile"),
    ],
)
def test_a_reference_the_run_cannot_be_scored_against_is_refused_before_the_run(runs, tmp_path, extra, key):
    out = tmp_path / "out"
    args = [*BASE, "+objective=reference", f"objective.target={runs['ref']}", *extra, f"output.dir={out}"]
    # run from tmp_path: from the checkout's root, `python -m` would import its steamlab/ over the installed one
    p = subprocess.run(
        [sys.executable, "-m", "steamlab", *args], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert p.returncode == 2, p.stderr
    assert key in p.stderr and "Traceback" not in p.stderr
    assert not out.exists()


def test_targets_naming_an_unknown_measure_are_refused_with_the_list(compose):
    from steamlab.core.registry import build

    cfg = compose([*BASE, "+objective=targets", "+objective.values.plume_hieght=3"])
    with pytest.raises(ValueError, match="plume_hieght.*plume_height"):
        build("objective", cfg.objective, steps=150).check()
    with pytest.raises(ValueError, match="objective.values is empty"):
        build("objective", compose([*BASE, "+objective=targets"]).objective, steps=150).check()


def test_the_main_returns_the_loss_for_hydras_sweepers(runs, tmp_path):
    """A multirun's jobs return their losses (what a sweeper reads, seen by a Hydra callback), and
    result.json keeps them."""
    import os

    args = [*BASE, "+objective=reference", f"objective.target={runs['ref']}", "scene.k_b=1.5,1.2"]
    spy = ["+hydra.callbacks.spy._target_=loss_spy.ReturnSpy", f"hydra.sweep.dir={tmp_path}"]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")]))
    p = subprocess.run(
        [sys.executable, "-m", "steamlab", "-m", *args, *spy],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    rows = [json.loads(line) for line in (tmp_path / "returns.jsonl").read_text().splitlines()]
    losses = {r["num"]: r["value"] for r in rows}
    assert losses[0] == 0.0 and losses[1] == pytest.approx(_result(runs["far"])["loss"], rel=1e-12)
    assert {n: _result(tmp_path / str(n))["loss"] for n in (0, 1)} == losses
