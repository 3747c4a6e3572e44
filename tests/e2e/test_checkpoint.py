"""Checkpoints and resume: a run killed with SIGKILL keeps its diagnostics, and resuming from
its last checkpoint reproduces the uninterrupted run bit for bit."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

ENV = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")
EXE = [sys.executable, "-c", "from steamlab.cli.run import main; main()"]
SCENE = ["grid.shape=[16,14,20]", "render=none", "run.progress=false", "output.fields_every=0"]
EVERY = 40


def steamlab(*args, cwd):
    return subprocess.run(EXE + list(args), cwd=cwd, capture_output=True, text=True, env=ENV, timeout=900)


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    """A run of (practically) endless steps, killed with SIGKILL once its third checkpoint exists."""
    d = tmp_path_factory.mktemp("ck")
    a = d / "A"
    proc = subprocess.Popen(
        EXE + SCENE + ["run.steps=1000000", f"output.checkpoint_every={EVERY}", f"output.dir={a}"],
        cwd=d,
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    target = a / "checkpoints" / f"step_{3 * EVERY:08d}.npz"
    t0 = time.monotonic()
    while not target.exists():
        if proc.poll() is not None:
            pytest.fail(f"the run ended before its checkpoint: {proc.stderr.read()[-3000:]!r}")
        if time.monotonic() - t0 > 600:
            proc.kill()
            pytest.fail("no checkpoint within 600 s")
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    return d, a


def test_killed_run_keeps_its_diagnostics(killed):
    _, a = killed
    diag = xr.open_dataset(a / "diagnostics.nc")
    steps = diag["step"].values
    assert len(steps) >= 3 * EVERY
    assert np.array_equal(steps, np.arange(1, len(steps) + 1))
    assert np.isfinite(diag["steam_mass"].values).all()
    res = json.loads((a / "result.json").read_text())  # written at the start and at every checkpoint
    assert res["status"] == "running"
    assert res["steps_completed"] >= 3 * EVERY and res["last_checkpoint"].endswith(".npz")


def test_resume_reproduces_the_uninterrupted_run_bit_for_bit(killed):
    d, a = killed
    cks = sorted((a / "checkpoints").glob("step_*[0-9].npz"))
    last = int(cks[-1].stem.split("_")[1])
    assert last >= 3 * EVERY and last % EVERY == 0
    end = last + 30
    b, c = d / "B", d / "C"
    r = steamlab(*SCENE, f"run.steps={end}", f"run.resume={a}", f"output.dir={b}", cwd=d)
    assert r.returncode == 0, r.stderr[-3000:]
    r = steamlab(*SCENE, f"run.steps={end}", f"output.dir={c}", cwd=d)
    assert r.returncode == 0, r.stderr[-3000:]
    fb, fc = xr.open_dataset(b / "fields.nc"), xr.open_dataset(c / "fields.nc")
    assert int(fb["step"].values[-1]) == int(fc["step"].values[-1]) == end
    assert int(fb["particle_count"].values[-1]) > 0  # droplets were carried over and kept forming
    for v in ("temperature", "vapor", "steam", "pressure", "u", "v", "w", "particle_count"):
        assert np.array_equal(fb[v].values[-1], fc[v].values[-1]), v
    db, dc = xr.open_dataset(b / "diagnostics.nc"), xr.open_dataset(c / "diagnostics.nc")
    assert np.array_equal(db["step"].values, np.arange(last + 1, end + 1))
    tail = dc.isel(time=slice(last, end))
    for v in db.data_vars:
        if v.startswith("seconds_") or "time" not in db[v].dims:
            continue
        assert np.array_equal(db[v].values, tail[v].values), v
    assert json.loads((b / "result.json").read_text())["resumed_from"].endswith(f"step_{last:08d}.npz")


def test_resume_refuses_a_changed_run(killed, tmp_path):
    d, a = killed
    for override, needles in (
        (["scene.rho=2.0"], ["run.resume", "scene"]),
        (["grid.shape=[16,14,22]"], ["run.resume", "grid"]),
        (["run.steps=10"], ["run.resume", "run.steps"]),
    ):
        args = [x for x in SCENE if not x.startswith("grid.shape") or not override[0].startswith("grid.shape")]
        r = steamlab(*args, *override, f"run.resume={a}", f"output.dir={tmp_path / 'x'}", cwd=d)
        assert r.returncode != 0
        text = r.stderr + r.stdout
        for n in needles:
            assert n in text, (n, text[-2000:])
        assert "Traceback" not in text
        assert not (tmp_path / "x" / "diagnostics.nc").exists()


def test_resume_from_nothing_is_refused(tmp_path):
    r = steamlab(*SCENE, f"run.resume={tmp_path / 'nope'}", f"output.dir={tmp_path / 'x'}", cwd=tmp_path)
    assert r.returncode != 0
    assert "run.resume" in r.stderr and "Traceback" not in r.stderr


def test_a_checkpoint_from_before_a_new_parameter_still_resumes(compose, tmp_path):
    """A checkpoint whose config lacks keys added since (here scene.rho_reading, scene.walls and
    advection.velocity, as one written before they existed) resumes: a missing key counts as its
    default, which the older steamlab ran.  A key that differs is still refused."""
    import yaml
    from omegaconf import OmegaConf

    from steamlab.core.build import build_run, load_resume
    from steamlab.records.checkpoint import save_checkpoint

    cfg = compose(SCENE + ["run.steps=4"])
    run = build_run(cfg)
    run.stepper.initialise()
    old = yaml.safe_load(OmegaConf.to_yaml(cfg, resolve=True))
    for section, key in (("scene", "rho_reading"), ("scene", "walls"), ("advection", "velocity")):
        assert key in old[section]
        del old[section][key]
    ck = save_checkpoint(tmp_path, run.state, {"W0": 0.0, "emitted": 0.0, "outflow": 0.0}, yaml.safe_dump(old))
    OmegaConf.update(cfg, "run.resume", str(ck))
    assert load_resume(cfg)["step"] == 0
    for override, key in (("scene.rho_reading=projection", "scene"), ("advection.velocity=bfecc", "advection")):
        changed = compose(SCENE + ["run.steps=4", override, f"run.resume={ck}"])
        with pytest.raises(ValueError, match=f"made with {key}="):
            load_resume(changed)
