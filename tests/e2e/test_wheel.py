"""The built wheel holds the package and its configs, and no peer port (benchmarks/ stays in
the repository): built offline from a copy of the checkout."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_wheel_has_the_package_and_no_peer_port(tmp_path):
    probe = (
        "import importlib.util as u, sys; sys.exit(0 if u.find_spec('wheel') or "
        "u.find_spec('setuptools.command.bdist_wheel') else 1)"
    )
    if subprocess.run([sys.executable, "-c", probe]).returncode:
        pytest.skip("no bdist_wheel here (setuptools < 70.1 without the wheel package): pip cannot build offline")
    src = tmp_path / "src"
    src.mkdir()
    for name in ("steamlab", "conf", "experiments", "hydra_plugins", "benchmarks", "pyproject.toml", "README.md"):
        p = ROOT / name
        if p.is_dir():
            shutil.copytree(p, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy(p, src / name)
    cmd = [
        sys.executable,
        "-m",
        "pip",
        "wheel",
        "-q",
        "--no-deps",
        "--no-build-isolation",
        str(src),
        "-w",
        str(tmp_path),
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    (wheel,) = tmp_path.glob("steamlab-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        sources = {n: z.read(n) for n in names if n.endswith(".py")}
    assert {n.split("/")[0] for n in names} == {"steamlab", "hydra_plugins", wheel.name.split("-py3")[0] + ".dist-info"}
    assert "steamlab/conf/config.yaml" in names and "steamlab/experiments/table3_1.yaml" in names
    assert "steamlab/pressure/masked_mic0.py" in names and "steamlab/conf/pressure/masked_iccg.yaml" in names
    assert not [n for n in names if re.search(r"peers|benchmarks", n)]
    assert not [n for n, s in sources.items() if re.search(rb"^\s*(import taichi|import warp|from phi\b)", s, re.M)]
    # every package of the checkout is in the wheel (a subpackage left out of pyproject's list
    # installs from a checkout in editable mode, and is missing from every other install)
    packages = [
        q.parent.relative_to(ROOT).as_posix()
        for top in ("steamlab", "hydra_plugins")
        for q in (ROOT / top).rglob("__init__.py")
        if "__pycache__" not in q.parts
    ]
    missing = [d for d in packages if f"{d}/__init__.py" not in names]
    assert not missing, f"packages not in the wheel (add them to [tool.setuptools] packages): {missing}"
    top = sorted(n for n in names if n.startswith("steamlab/") and n.count("/") == 1)
    assert top == ["steamlab/__init__.py", "steamlab/__main__.py", "steamlab/api.py"]
