"""A third-party plugin package end to end: tests/thirdparty/steamlab_upwind registers
``advection=donor_cell`` through the entry-point group ``steamlab.plugins`` and ships its
config through ``steamlab.conf``; ``steamlab advection=donor_cell`` then runs.

The package is made visible without pip or network, as an installer would leave it: its
files are copied into a directory with a ``steamlab_upwind-0.1.0.dist-info`` holding
``METADATA`` and the ``entry_points.txt`` written from the package's own pyproject.toml,
and that directory goes on PYTHONPATH of the subprocesses.  The main test process sees the
package only if it is installed (then the contract tests there cover it too)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import xarray as xr

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "tests" / "thirdparty" / "steamlab_upwind"
TINY = ["run.steps=5", "grid.shape=[8,8,8]", "render=none", "run.progress=false"]


def entry_points_txt(pyproject: Path) -> str:
    """entry_points.txt (the format importlib.metadata reads) of a pyproject's [project.entry-points]."""
    groups = tomllib.loads(pyproject.read_text())["project"]["entry-points"]
    return "".join(f"[{g}]\n" + "".join(f"{k} = {v}\n" for k, v in eps.items()) + "\n" for g, eps in groups.items())


def env_with(site: Path) -> dict:
    env = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")
    env["PYTHONPATH"] = os.pathsep.join([str(site)] + [p for p in [env.get("PYTHONPATH")] if p])
    return env


def run(args, site, cwd, timeout=900):
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, env=env_with(site), capture_output=True, text=True, timeout=timeout
    )


def steamlab(*args, site, cwd):
    return run(["-c", "from steamlab.cli.run import main; main()", *args], site, cwd)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """A directory on which the package is 'installed': its modules and a hand-made dist-info."""
    d = tmp_path_factory.mktemp("thirdparty") / "site"
    shutil.copytree(
        PACKAGE / "steamlab_upwind",
        d / "steamlab_upwind",
        ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"),
    )
    meta = tomllib.loads((PACKAGE / "pyproject.toml").read_text())["project"]
    info = d / f"steamlab_upwind-{meta['version']}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {meta['name']}\nVersion: {meta['version']}\n")
    (info / "entry_points.txt").write_text(entry_points_txt(PACKAGE / "pyproject.toml"))
    return d


def test_the_main_process_sees_the_package_only_when_installed():
    import importlib.util
    from importlib.metadata import entry_points

    from steamlab.core.registry import names

    installed = importlib.util.find_spec("steamlab_upwind") is not None and any(
        ep.value == "steamlab_upwind.donor_cell" for ep in entry_points(group="steamlab.plugins")
    )
    assert ("donor_cell" in names("advection")) == installed


def test_the_registry_and_the_search_path_include_it(site, tmp_path):
    code = (
        "import json; from steamlab.core.registry import names, config_search_paths; "
        "from steamlab.api import compose; cfg = compose(['advection=donor_cell']); "
        "print(json.dumps({'names': names('advection'), 'paths': config_search_paths(), "
        "'cfg': dict(cfg.advection)}))"
    )
    r = run(["-c", code], site, tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert "donor_cell" in out["names"] and "semi_lagrangian" in out["names"]
    assert ["steamlab.conf:upwind", "pkg://steamlab_upwind.conf"] in out["paths"]
    assert out["cfg"] == {"name": "donor_cell", "cfl": 0.9, "max_substeps": 64}


def test_steamlab_runs_with_the_third_party_scheme(site, tmp_path):
    out = tmp_path / "run"
    r = steamlab("advection=donor_cell", "advection.cfl=0.5", *TINY, f"hydra.run.dir={out}", site=site, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "completed" and result["steps_completed"] == 5
    with xr.open_dataset(out / "diagnostics.nc") as d:
        assert d.sizes["time"] == 5
        assert json.loads(d.attrs["choices_json"])["advection"] == "donor_cell"
        assert "name: donor_cell" in d.attrs["config_yaml"] and "cfl: 0.5" in d.attrs["config_yaml"]
        assert json.loads(d.attrs["overrides_json"])[:2] == ["advection=donor_cell", "advection.cfl=0.5"]
    with xr.open_dataset(out / "fields.nc") as f:
        assert f.sizes["x_c"] == 8 and bool(f["temperature"].notnull().all())


def test_a_typo_in_its_parameter_fails_naming_the_key(site, tmp_path):
    r = steamlab(
        "advection=donor_cell",
        "advection.cfll=0.5",
        *TINY,
        f"hydra.run.dir={tmp_path / 'run'}",
        site=site,
        cwd=tmp_path,
    )
    assert r.returncode != 0
    assert "advection.cfll" in r.stderr and "DonorCellParams" in r.stderr, r.stderr[-2000:]
    r = steamlab(
        "advection=donor_cell",
        "advection.cfl=2.0",
        *TINY,
        f"hydra.run.dir={tmp_path / 'run2'}",
        site=site,
        cwd=tmp_path,
    )
    assert r.returncode == 2 and "advection.cfl=2.0" in r.stderr, r.stderr[-2000:]
    assert not list(tmp_path.rglob("diagnostics.nc"))


def test_the_registry_driven_contract_tests_pass_for_it(site, tmp_path):
    """With the package on the path the contract tests pick it up, and it passes them."""
    r = run(
        [
            "-m",
            "pytest",
            "-v",
            "-p",
            "no:cacheprovider",
            str(REPO / "tests" / "contract" / "test_plugins.py"),
            "-k",
            "donor_cell or has_a_config_file",
        ],
        site,
        tmp_path,
    )  # not the checkout: steamlab as installed
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "test_advection_dt0_zero_velocity_and_constants[advection=donor_cell] PASSED" in r.stdout, r.stdout[-3000:]


def test_pip_install_lays_out_the_same_entry_points(tmp_path):
    """``pip install`` of the package (offline, no build isolation) installs the config files and
    the entry points the hand-made dist-info imitates; needs a setuptools that builds wheels
    (setuptools >= 70.1, or the wheel package), else it is skipped."""
    # asked in a fresh interpreter: importing setuptools here, after other tests' imports,
    # can trip its distutils shim
    probe = (
        "import importlib.util as u, sys; sys.exit(0 if u.find_spec('wheel') or "
        "u.find_spec('setuptools.command.bdist_wheel') else 1)"
    )
    if subprocess.run([sys.executable, "-c", probe], capture_output=True, timeout=120).returncode != 0:
        pytest.skip("no bdist_wheel here (setuptools < 70.1 without the wheel package): pip cannot build offline")
    target = tmp_path / "target"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-build-isolation",
            "--no-deps",
            "--no-index",
            "--target",
            str(target),
            str(PACKAGE),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert (target / "steamlab_upwind" / "conf" / "advection" / "donor_cell.yaml").is_file()
    (info,) = target.glob("steamlab_upwind-*.dist-info")
    text = (info / "entry_points.txt").read_text()
    assert "[steamlab.plugins]" in text and "steamlab_upwind.donor_cell" in text
    assert "[steamlab.conf]" in text and "steamlab_upwind.conf" in text


def test_the_plugin_listing_shows_it_with_its_config_defaults(site, tmp_path):
    code = "from steamlab.cli.plugins import plugins_main; plugins_main()"
    r = run(["-c", code, "advection", "--json"], site, tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    listing = json.loads(r.stdout)["advection"]
    assert "donor_cell" in listing and "muscl" in listing
    assert listing["donor_cell"]["module"] == "steamlab_upwind.donor_cell"
    assert listing["donor_cell"]["params"]["cfl"]["default"] == 0.9
