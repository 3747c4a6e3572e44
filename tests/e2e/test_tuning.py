"""A tuning sweep end to end (docs/tuning.md): a target run, ``steamlab -m hydra/sweeper=optuna
+objective=reference``, ``steamlab-collect``, and analysis/tuning.ipynb on what it wrote.  What
tuning.json says is checked against the jobs' own files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ANALYSIS = Path(__file__).resolve().parents[2] / "analysis"
BASE = ["grid.shape=[16,16,16]", "run.steps=100", "output.fields_every=50", "render=none", "run.progress=false"]


def _steamlab(*args, cwd, timeout=900):
    """``steamlab ARGS`` run from ``cwd`` (not the checkout's root, whose steamlab/ would shadow the install)."""
    env = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")
    return subprocess.run(
        [sys.executable, "-m", "steamlab", *args], capture_output=True, text=True, timeout=timeout, env=env, cwd=cwd
    )


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tuning")
    target = tmp / "target"
    p = _steamlab(*BASE, "scene.k_b=2.0", f"output.dir={target}", cwd=tmp)
    assert p.returncode == 0, p.stderr
    out = tmp / "sweep"
    p = _steamlab(
        "-m",
        "hydra/sweeper=optuna",
        "+objective=reference",
        f"objective.target={target}",
        "scene.k_b=interval(1.0,3.0)",
        "hydra.sweeper.n_trials=4",
        *BASE,
        f"hydra.sweep.dir={out}",
        cwd=tmp,
    )
    assert p.returncode == 0, p.stderr
    p = subprocess.run(
        [sys.executable, "-m", "steamlab.cli.collect", str(out)], capture_output=True, text=True, timeout=600, cwd=tmp
    )
    assert p.returncode == 0, p.stderr
    assert "tuning.json" in p.stdout
    return out


def test_tuning_json_names_the_best_trial_as_its_job_scored_it(sweep):
    t = json.loads((sweep / "tuning.json").read_text())
    assert t["counts"] == {"COMPLETE": 4} and len(t["trials"]) == 4
    losses = {}
    for r in t["trials"]:
        job = Path(r["job_dir"])
        assert job == sweep / str(r["number"])
        result = json.loads((job / "result.json").read_text())
        assert result["loss"] == r["value"]  # the value Optuna was told is the job's own loss
        overrides = yaml.safe_load((job / ".hydra" / "overrides.yaml").read_text())
        k_b = float(next(o.split("=", 1)[1] for o in overrides if o.startswith("scene.k_b=")))
        assert k_b == pytest.approx(r["params"]["scene.k_b"], rel=1e-12) and 1.0 <= k_b <= 3.0
        losses[r["number"]] = r["value"]
    best = min(losses, key=losses.get)
    assert t["best_trial"] == best and t["best_value"] == losses[best]
    assert t["best_params"] == t["trials"][best]["params"] and t["best_job_dir"] == str(sweep / str(best))
    assert t["sampler"] == "tpe" and t["direction"] == "minimize" and t["n_trials_requested"] == 4
    for picture in ("tuning_history.png", "tuning_frames.png"):
        assert picture in t["pictures"] and (sweep / picture).stat().st_size > 1000
    assert "importances" in t and "tuning_importance.png" not in t["pictures"]  # one parameter: none
    report = (sweep / "tuning.md").read_text()
    assert f"**Best: trial {best}, value {losses[best]:.6g}**" in report


def test_the_tuning_notebook_runs_on_the_collected_sweep(sweep):
    try:
        import nbclient
        import nbformat
    except ImportError as exc:
        pytest.fail(f"the notebook test needs nbformat and nbclient (the 'test' extra): {exc}", pytrace=False)
    nb = nbformat.read(ANALYSIS / "tuning.ipynb", as_version=4)
    os.environ["STEAMLAB_TUNING"] = str(sweep)
    try:
        nbclient.NotebookClient(
            nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(ANALYSIS)}}
        ).execute()
    finally:
        os.environ.pop("STEAMLAB_TUNING", None)
    text = json.dumps([c.get("outputs", []) for c in nb.cells if c.cell_type == "code"])
    best = json.loads((sweep / "tuning.json").read_text())["best_trial"]
    assert f"at trial {best}" in text and "Terms of the best run's loss" in text
    assert text.count("image/png") >= 2  # the search, and the best run beside the target
